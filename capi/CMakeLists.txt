# libtddm: the C interface (include/tddm/tddm.h) as a shared library with every engine library inside
# it, exporting only the tddm_* symbols (tddm.map).
add_library(tddm_shared SHARED tddm_c.cpp)
target_include_directories(tddm_shared PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(tddm_shared PRIVATE tddm_infer tddm_nn tddm_data tddm_sim tddm_autograd tddm_util)
target_link_options(tddm_shared PRIVATE "-Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/tddm.map")
if(NOT TDDM_SANITIZE AND NOT TDDM_FUZZ)  # the sanitizer runtimes are linked into executables only
  target_link_options(tddm_shared PRIVATE -Wl,--no-undefined)
endif()
set_target_properties(tddm_shared PROPERTIES OUTPUT_NAME tddm EXPORT_NAME tddm VERSION ${PROJECT_VERSION} SOVERSION 1
                                             LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tddm.map)
add_library(tddm::tddm ALIAS tddm_shared)

# cmake --install: the library, the header, the CLI and a CMake package (find_package(tddm) ->
# tddm::tddm), usable from any prefix.
include(CMakePackageConfigHelpers)
install(TARGETS tddm_shared EXPORT tddmTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${PROJECT_SOURCE_DIR}/include/tddm/tddm.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tddm)
install(EXPORT tddmTargets NAMESPACE tddm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tddm)
configure_package_config_file(tddmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/tddmConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tddm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tddmConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tddmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/tddmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tddm)
