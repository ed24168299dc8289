# A small real model bundle over the ICT template, shared by the tests and the
# benchmarks (bench/model_bench; no GoogleTest in it).
add_library(facetune_model_testing STATIC test_model.cc)
target_link_libraries(facetune_model_testing
  PUBLIC facetune_bundle facetune_nn facetune_testing_data
  PRIVATE facetune_model facetune_topology facetune_warnings)

facetune_test(model_test
  SOURCES bundle_test.cc face_model_test.cc weight_precision_test.cc
  LIBS facetune_model facetune_model_testing facetune_bundle_proto facetune_util
    ZLIB::ZLIB)

facetune_test(retarget_session_test
  SOURCES retarget_session_test.cc
  LIBS facetune_retarget facetune_model facetune_model_testing)
