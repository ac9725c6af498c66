tddm_add_test(test_model_parity SOURCES test_model_parity.cpp LIBS tddm_nn)
tddm_add_test(test_model SOURCES test_model.cpp LIBS tddm_nn)
tddm_add_test(test_encoder_dense SOURCES test_encoder_dense.cpp LIBS tddm_nn)
