tddm_add_test(test_world SOURCES test_map.cpp test_traffic.cpp test_generate.cpp test_render.cpp test_split_seeds.cpp test_split.cpp LIBS tddm_world)
