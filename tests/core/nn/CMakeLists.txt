facetune_test(nn_test SOURCES nn_test.cc LIBS facetune_nn)
facetune_test(linear_path_test SOURCES linear_path_test.cc LIBS facetune_nn)
