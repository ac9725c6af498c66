add_test(NAME cli_user_paths COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py $<TARGET_FILE:tddm>)
set_tests_properties(cli_user_paths PROPERTIES TIMEOUT 600)
if(TDDM_WITH_MPI)
  # mpirun -np 1/2/4 against one process (issue 19); skips (77) where mpirun is absent.
  add_test(NAME mpi_bit_identical COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi.py $<TARGET_FILE:tddm>)
  set_tests_properties(mpi_bit_identical PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
endif()
# SIGKILL mid-training resumes to the same bits; a full disk (RLIMIT_FSIZE) ends every writer cleanly.
add_test(NAME crash_safety COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_crash_safety.py $<TARGET_FILE:tddm>)
set_tests_properties(crash_safety PROPERTIES TIMEOUT 900)
