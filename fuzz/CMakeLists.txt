# libFuzzer targets, one per file format we parse (docs/fuzzing.md). Each fuzz/<name>_fuzz.cpp is one
# executable probefield_fuzz_<name>; corpora live in fuzz/corpus/<name>/.
file(GLOB PF_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
set(PF_FUZZ_TARGETS)
foreach(src ${PF_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" name ${name})
  add_executable(probefield_fuzz_${name} ${src})
  target_link_libraries(probefield_fuzz_${name} PRIVATE probefield_lib)
  target_link_options(probefield_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_options(probefield_fuzz_${name} PRIVATE ${PF_WARNINGS})
  list(APPEND PF_FUZZ_TARGETS probefield_fuzz_${name})
endforeach()
add_custom_target(probefield_fuzz DEPENDS ${PF_FUZZ_TARGETS})
