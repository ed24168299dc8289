# tests for core/render
facetune_test(render_test
  SOURCES image_test.cc png_test.cc rasterizer_test.cc colormap_test.cc
          text_test.cc contact_sheet_test.cc
  LIBS facetune_render facetune_mesh)
