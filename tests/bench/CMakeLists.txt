tddm_add_test(test_bench SOURCES test_bench.cpp LIBS tddm_bench)
