# server/: facetune-server, the gRPC service over core/model (docs in
# server/README.md). facetune_server_lib holds everything but main() so that
# tests/server can run the real service in-process.
add_library(facetune_server_lib
  model_repository.cc)
target_include_directories(facetune_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_server_lib
  PUBLIC facetune_model facetune_proto gRPC::grpc++ absl::status
    absl::statusor
  PRIVATE facetune_mesh facetune_bundle glog::glog absl::strings
    absl::synchronization facetune_warnings)
