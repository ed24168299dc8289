# tests for core/eval
facetune_test(deformation_transfer_test
  SOURCES deformation_transfer_test.cc
  LIBS facetune_deformation_transfer facetune_mesh)
