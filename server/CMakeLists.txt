# server/: facetune-server, the gRPC service over core/model (docs in
# server/README.md). facetune_server_lib holds everything but main() so that
# tests/server can run the real service in-process.
add_library(facetune_server_lib
  auth.cc
  cpu_affinity.cc
  model_repository.cc
  facetune_service.cc
  register_wire.cc
  user_mesh_wire.cc
  retarget_stream.cc
  retarget_wire.cc
  wire.cc
  memory_budget.cc
  metrics_endpoint.cc
  prometheus_telemetry.cc
  server.cc
  worker_pool.cc)
target_include_directories(facetune_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_server_lib
  PUBLIC facetune_model facetune_retarget facetune_rig_export facetune_data
    facetune_proto gRPC::grpc++
    gRPC::grpc++_reflection
    absl::status
    absl::statusor
    absl::strings
    prometheus-cpp::core
  PRIVATE facetune_mesh facetune_bundle glog::glog
    absl::synchronization facetune_warnings)

add_executable(facetune-server main.cc)
target_link_libraries(facetune-server PRIVATE facetune_server_lib CLI11::CLI11
  glog::glog torch facetune_warnings)
install(TARGETS facetune-server RUNTIME DESTINATION bin)
