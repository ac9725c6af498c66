tddm_add_test(test_gradcheck SOURCES test_gradcheck.cpp LIBS tddm_autograd)
tddm_add_test(test_tape SOURCES test_tape.cpp LIBS tddm_autograd)
tddm_add_test(test_torch_parity SOURCES test_torch_parity.cpp LIBS tddm_autograd)
tddm_add_test(test_gemm SOURCES test_gemm.cpp LIBS tddm_autograd)
