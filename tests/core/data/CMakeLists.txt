facetune_test(dataset_test SOURCES dataset_test.cc LIBS facetune_data)
facetune_test(ict_synth_test SOURCES ict_synth_test.cc LIBS facetune_data facetune_eval)
facetune_test(ict_variants_test SOURCES ict_variants_test.cc
  LIBS facetune_data facetune_eval)
facetune_test(arkit_names_test SOURCES arkit_names_test.cc LIBS facetune_data)
facetune_test(performance_test SOURCES performance_test.cc LIBS facetune_data)
facetune_test(face_registration_test SOURCES face_registration_test.cc
  LIBS facetune_data facetune_testing_data GTest::gmock)
facetune_test(user_head_benchmark_test SOURCES user_head_benchmark_test.cc
  LIBS facetune_data facetune_testing_data)
