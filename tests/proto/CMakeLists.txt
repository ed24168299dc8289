facetune_test(proto_test SOURCES proto_test.cc LIBS facetune_proto)
