# tests for core/render
facetune_test(render_test
  SOURCES image_test.cc png_test.cc rasterizer_test.cc colormap_test.cc
          text_test.cc contact_sheet_test.cc
  LIBS facetune_render facetune_mesh)

if(FACETUNE_BUILD_BENCH)
  # The top level finds benchmark after tests/ is added; find it here too.
  find_package(benchmark CONFIG REQUIRED)
  add_executable(render_bench render_bench.cc)
  target_link_libraries(render_bench PRIVATE facetune_render facetune_mesh
    facetune_testing_data benchmark::benchmark facetune_warnings)
endif()
