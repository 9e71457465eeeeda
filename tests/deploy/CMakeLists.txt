# Deployment files (deploy/k8s, deploy/systemd, deploy/Containerfile) checked
# against the flags and environment variables the binaries accept.
find_program(RELIEF_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(RELIEF_BUILD_TESTS AND RELIEF_SYSTEM_PYTHON)
  add_test(NAME deploy_check
           COMMAND ${RELIEF_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_deploy.py
                   --bin ${CMAKE_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(deploy_check PROPERTIES LABELS "deploy" TIMEOUT 120)
endif()
