# Each fuzz/*_fuzzer.cpp is one libFuzzer target; run them with `make fuzz`,
# which builds the target `fuzzers` (all of them, and not the tool).
file(GLOB FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzzer.cpp)
add_custom_target(fuzzers)
foreach(source IN LISTS FUZZERS)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE bulgekit::bulgekit)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzzers ${name})
endforeach()
