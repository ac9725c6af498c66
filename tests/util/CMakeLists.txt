tddm_add_test(test_util SOURCES test_config.cpp test_rng.cpp test_parallel.cpp test_fields.cpp test_chunk_codec.cpp test_h5_guards.cpp LIBS tddm_util)
tddm_add_test(test_loop_pool SOURCES test_loop_pool.cpp LIBS tddm_util)
