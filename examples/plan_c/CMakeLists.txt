# A program that plans with libtddm from an installed package:
#   cmake --install build --prefix /opt/tddm
#   cmake -S examples/plan_c -B /tmp/plan_c -DCMAKE_PREFIX_PATH=/opt/tddm && cmake --build /tmp/plan_c
#   /tmp/plan_c/plan_scene models/tddm-world scenes.h5 0
cmake_minimum_required(VERSION 3.25)
project(tddm_plan_c LANGUAGES C)
find_package(tddm 0.9 REQUIRED)
add_executable(plan_scene plan_scene.c)
target_link_libraries(plan_scene PRIVATE tddm::tddm)
