# tests for core/util
facetune_test(compression_test SOURCES compression_test.cc LIBS facetune_util)
