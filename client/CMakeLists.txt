# client/: the `facetune` CLI. facetune_client_lib holds everything but the
# command line (the RPC client, the subcommands, batch jobs, channel setup,
# render) so that tests/client can drive it against an in-process server.
add_library(facetune_client_lib
  convert.cc
  render.cc
  rpc_client.cc
  commands.cc
  user_head.cc
  batch_spec.cc
  glob.cc
  progress.cc
  batch.cc
  channel.cc
  live_link_csv.cc
  register.cc
  retarget.cc
  retarget_stream.cc
  rig_glb.cc)
target_include_directories(facetune_client_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_client_lib
  PUBLIC facetune_mesh facetune_render facetune_proto gRPC::grpc++ absl::status absl::statusor
    absl::synchronization
  PRIVATE facetune_util facetune_gltf facetune_data facetune_rig_export
    nlohmann_json::nlohmann_json
    absl::strings facetune_warnings)

# The command line: main() and one Add*Command per subcommand
# (cli_commands.h); CLI11 stays out of facetune_client_lib.
add_executable(facetune
  main.cc
  cli_connection.cc
  cli_local_commands.cc
  cli_rpc_commands.cc
  cli_batch_command.cc
  cli_retarget_command.cc
  cli_register_command.cc)
target_link_libraries(facetune PRIVATE facetune_client_lib CLI11::CLI11
  facetune_util absl::strings facetune_warnings)
install(TARGETS facetune RUNTIME DESTINATION bin)
