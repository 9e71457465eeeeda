# Farm end-to-end tests: real relief-coordinator and relief-worker processes
# on 127.0.0.1 (free ports), driven by farm_e2e.py (stdlib only, Debian's
# /usr/bin/python3). exr_identical compares images bit for bit.
add_executable(exr_identical exr_identical.cpp)
target_link_libraries(exr_identical PRIVATE OpenImageIO::OpenImageIO relief::warnings)
add_executable(ulp_nudge ulp_nudge.cpp)
target_link_libraries(ulp_nudge PRIVATE OpenImageIO::OpenImageIO relief::warnings)

if(RELIEF_BUILD_TESTS)
  find_program(RELIEF_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT RELIEF_SYSTEM_PYTHON)
    find_program(RELIEF_SYSTEM_PYTHON NAMES python3)
  endif()
  set(_e2e_cases basic one_vs_two_workers kill_worker kill_coordinator corrupt_tile bad_requests
                 cancel drain)
  foreach(_case IN LISTS _e2e_cases)
    add_test(NAME e2e_${_case}
             COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/farm_e2e.py
                     --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work --case ${_case})
    set_tests_properties(e2e_${_case} PROPERTIES LABELS "e2e" TIMEOUT 180)
  endforeach()
  # Issue 14's attacks on the coordinator (farm_attacks.py), each followed by
  # a good job that must still finish.
  set(_attack_cases slow_sockets big_bodies image_flood lease_theft lease_hoarding full_disk
                    corrupt_blob integrity_check fairness content_type auth_and_logs poison_job)
  foreach(_case IN LISTS _attack_cases)
    add_test(NAME attack_${_case}
             COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/farm_attacks.py
                     --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
                     --work ${CMAKE_CURRENT_BINARY_DIR}/attacks --case ${_case})
    set_tests_properties(attack_${_case} PROPERTIES LABELS "e2e;attack" TIMEOUT 240)
  endforeach()
  # Frame sequences (issue 17): 24 frames through two workers, each
  # bit-identical to relief render --frame N; bad frames and keyframes.
  foreach(_case IN ITEMS sequence errors)
    add_test(NAME e2e_frames_${_case}
             COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/frames_e2e.py
                     --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work-frames-${_case} --case ${_case})
    set_tests_properties(e2e_frames_${_case} PROPERTIES LABELS "e2e" TIMEOUT 400)
  endforeach()
  # The dashboard in headless chromium over the DevTools protocol (skipped,
  # exit 77, where chromium is missing).
  add_test(NAME e2e_dashboard
           COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_e2e.py
                   --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
                   --work ${CMAKE_CURRENT_BINARY_DIR}/work-dashboard --case dashboard)
  set_tests_properties(e2e_dashboard PROPERTIES LABELS "e2e" TIMEOUT 400 SKIP_RETURN_CODE 77)
  # Textures and the blob store (texture_e2e.py): the terrain scene through
  # the farm, bit-identical to relief render, and the blob attacks.
  foreach(_case IN ITEMS terrain blob_attacks)
    add_test(NAME e2e_texture_${_case}
             COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/texture_e2e.py
                     --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work-texture-${_case} --case ${_case})
    set_tests_properties(e2e_texture_${_case} PROPERTIES LABELS "e2e" TIMEOUT 300)
  endforeach()
  # Displaced meshes (mesh_e2e.py): Wuson.ply through the farm, bit-identical
  # to relief render, and bad models refused or failed without a crash.
  foreach(_case IN ITEMS wuson bad_models)
    add_test(NAME e2e_mesh_${_case}
             COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mesh_e2e.py
                     --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work-mesh-${_case} --case ${_case})
    set_tests_properties(e2e_mesh_${_case} PROPERTIES LABELS "e2e" TIMEOUT 300)
  endforeach()
  # Bad input (issue 14): refused with its JSON path, never a crash or a hang.
  foreach(_case IN ITEMS params kinds json ranges runaway timelimit render)
    add_test(NAME e2e_input_${_case}
             COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/input_e2e.py
                     --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work-input-${_case} --case ${_case})
    set_tests_properties(e2e_input_${_case} PROPERTIES LABELS "e2e" TIMEOUT 180)
  endforeach()
endif()
