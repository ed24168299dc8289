# core/nn: FaceTuneGAN's networks in libtorch (the only core area that links it).
add_library(facetune_nn csr_op.cc layers.cc facetune_gan.cc)
target_include_directories(facetune_nn PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_nn
  PUBLIC facetune_topology ${TORCH_LIBRARIES} absl::status absl::statusor
  PRIVATE absl::strings facetune_warnings)
