add_executable(mesh_codec_bench mesh_codec_bench.cc)
target_link_libraries(mesh_codec_bench PRIVATE facetune_mesh facetune_testing_data
  benchmark::benchmark facetune_warnings)

add_executable(nn_bench nn_bench.cc)
target_link_libraries(nn_bench PRIVATE facetune_nn facetune_testing_data
  benchmark::benchmark facetune_warnings)
target_compile_options(nn_bench PRIVATE -Wno-unused-parameter -Wno-pedantic)

add_executable(train_bench train_bench.cc)
target_link_libraries(train_bench PRIVATE facetune_training facetune_data
  facetune_testing_data benchmark::benchmark facetune_warnings)
target_compile_options(train_bench PRIVATE -Wno-unused-parameter -Wno-pedantic)
