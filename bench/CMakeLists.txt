add_executable(mesh_codec_bench mesh_codec_bench.cc)
target_link_libraries(mesh_codec_bench PRIVATE facetune_mesh facetune_testing_data
  benchmark::benchmark facetune_warnings)

add_executable(nn_bench nn_bench.cc)
target_link_libraries(nn_bench PRIVATE facetune_nn facetune_testing_data
  benchmark::benchmark facetune_warnings)

add_executable(train_bench train_bench.cc)
target_link_libraries(train_bench PRIVATE facetune_training facetune_data
  facetune_testing_data benchmark::benchmark facetune_warnings)

# facetune-loadgen: closed-loop Transfer load on facetune-server against the
# in-process model call (docs/performance.md, "Service").
add_executable(facetune-loadgen
  load_gen.cc
  load_gen_run.cc
  load_gen_server.cc
  load_gen_workload.cc
  load_gen_loop.cc
  load_gen_baseline.cc
  load_gen_report.cc
  load_gen_stream.cc
  latency_stats.cc
  proc_stats.cc)
target_link_libraries(facetune-loadgen PRIVATE facetune_model facetune_bundle
  facetune_mesh facetune_proto facetune_client_lib facetune_server_lib
  facetune_testing_data
  facetune_testing_net gRPC::grpc++ CLI11::CLI11 nlohmann_json::nlohmann_json
  absl::str_format absl::strings torch facetune_warnings)

add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE facetune_render facetune_mesh
  facetune_testing_data benchmark::benchmark facetune_warnings)

add_executable(topology_bench topology_bench.cc)
target_link_libraries(topology_bench PRIVATE facetune_topology
  facetune_testing_data benchmark::benchmark facetune_warnings)

add_executable(deformation_transfer_bench deformation_transfer_bench.cc)
target_link_libraries(deformation_transfer_bench PRIVATE
  facetune_deformation_transfer facetune_mesh facetune_testing_data
  benchmark::benchmark facetune_warnings)

# FaceModel and bundle benchmark on tests/core/model's test bundle (its
# facetune_model_testing library exists with FACETUNE_BUILD_TESTS).
if(TARGET facetune_model_testing)
  add_executable(model_bench model_bench.cc)
  target_link_libraries(model_bench PRIVATE facetune_model
    facetune_model_testing facetune_util benchmark::benchmark facetune_warnings)
endif()

# A few seconds of load at concurrency 2 on the real server binary, so that
# the load generator does not rot.
if(FACETUNE_BUILD_TESTS AND TARGET write_test_bundle)
  add_test(NAME bench.loadgen_smoke
    COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
      bash ${CMAKE_CURRENT_SOURCE_DIR}/loadgen_smoke_test.sh
        $<TARGET_FILE:facetune-loadgen> $<TARGET_FILE:facetune-server>
        $<TARGET_FILE:write_test_bundle>)
  set_tests_properties(bench.loadgen_smoke PROPERTIES TIMEOUT 60)
endif()
