# tests for core/topology
facetune_test(spiral_test SOURCES spiral_test.cc LIBS facetune_topology)
facetune_test(hierarchy_test SOURCES hierarchy_test.cc LIBS facetune_topology)
facetune_test(laplacian_test SOURCES laplacian_test.cc LIBS facetune_topology)
facetune_test(topology_serialize_test SOURCES serialize_test.cc
  LIBS facetune_topology ZLIB::ZLIB)
facetune_test(decimate_test SOURCES decimate_test.cc LIBS facetune_topology facetune_mesh)
facetune_test(nonrigid_icp_test SOURCES nonrigid_icp_test.cc LIBS facetune_topology facetune_mesh)
facetune_test(normal_detail_basis_test SOURCES normal_detail_basis_test.cc LIBS facetune_topology facetune_mesh)
