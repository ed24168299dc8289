facetune_test(nn_test SOURCES nn_test.cc LIBS facetune_nn)
target_compile_options(nn_test PRIVATE -Wno-unused-parameter -Wno-pedantic)
facetune_test(linear_path_test SOURCES linear_path_test.cc LIBS facetune_nn)
target_compile_options(linear_path_test PRIVATE -Wno-unused-parameter -Wno-pedantic)
