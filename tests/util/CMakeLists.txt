tddm_add_test(test_util SOURCES test_config.cpp test_rng.cpp test_parallel.cpp test_fields.cpp LIBS tddm_util)
tddm_add_test(test_loop_pool SOURCES test_loop_pool.cpp LIBS tddm_util)
