# Sanitizer and fuzzing builds (docs/fuzzing.md).
#   -DPROBEFIELD_SANITIZE=address,undefined   instruments every target with those sanitizers
#   -DPROBEFIELD_FUZZ=ON                      adds the libFuzzer targets in fuzz/ (clang only); the
#                                             library then also carries libFuzzer's coverage hooks, so
#                                             one build serves the sanitized tests and the fuzzers
# Debian's libraries (OpenImageIO, TBB, OpenCV, Embree) stay uninstrumented: the sanitizers see our
# code and what it passes to them; scripts/sanitizer.supp lists the few reports from inside them.
set(PROBEFIELD_SANITIZE "" CACHE STRING
    "Sanitizers, as -fsanitize= takes them (e.g. address,undefined); empty: none")
option(PROBEFIELD_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)

if(PROBEFIELD_SANITIZE)
  # Stop at the first report (a sanitizer finding is a failure, not a warning) and keep frames for
  # readable stacks.
  set(PF_SANITIZE_FLAGS -fsanitize=${PROBEFIELD_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${PF_SANITIZE_FLAGS})
  add_link_options(-fsanitize=${PROBEFIELD_SANITIZE})
  message(STATUS "probefield: sanitizers ${PROBEFIELD_SANITIZE}")
endif()

if(PROBEFIELD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PROBEFIELD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
