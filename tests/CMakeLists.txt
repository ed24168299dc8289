include(GoogleTest)

add_library(facetune_testing INTERFACE)
target_link_libraries(facetune_testing INTERFACE facetune_testing_data GTest::gtest)

# facetune_test(NAME SOURCES... LIBS ...): one gtest binary, registered with ctest.
function(facetune_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} facetune_testing
    GTest::gtest_main facetune_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}")
endfunction()

add_subdirectory(core/mesh)
add_subdirectory(core/render)
add_subdirectory(core/topology)
add_subdirectory(core/data)
add_subdirectory(core/eval)
add_subdirectory(core/nn)
add_subdirectory(core/model)
add_subdirectory(core/util)
facetune_test(metrics_test SOURCES core/eval/metrics_test.cc LIBS facetune_eval)
facetune_test(rig_metrics_test SOURCES core/eval/rig_metrics_test.cc LIBS facetune_eval)
facetune_test(stream_metrics_test SOURCES core/eval/stream_metrics_test.cc LIBS facetune_eval)
add_subdirectory(client)
add_subdirectory(trainer)
add_subdirectory(proto)
add_subdirectory(deploy)
add_subdirectory(server)
add_subdirectory(python)

# scripts/check-function-size.py (run by scripts/check-style.sh) on
# generated code: what it counts and what it reports.
add_test(NAME style.check_function_size
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_function_size_test.sh
    ${PROJECT_SOURCE_DIR}/scripts/check-function-size.py)

# The bundles shipped under models/: SHA-256, served, test figures recomputed.
add_test(NAME models.shipped
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/models/shipped_models_test.sh
      $<TARGET_FILE:facetune-train> $<TARGET_FILE:facetune-server>
      $<TARGET_FILE:facetune>)
set_tests_properties(models.shipped PROPERTIES TIMEOUT 1800)
