tddm_add_test(test_sweep SOURCES test_sweep.cpp LIBS tddm_sweep tddm_world)
