# End-to-end and golden tests (real processes on loopback). Unit tests live
# beside their code as *_test.cpp; this folder gains its first cases with the
# renderer and farm issues.
