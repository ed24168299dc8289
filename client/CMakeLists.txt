add_executable(facetune main.cc convert.cc)
target_link_libraries(facetune PRIVATE facetune_mesh CLI11::CLI11 facetune_warnings)
install(TARGETS facetune RUNTIME DESTINATION bin)
