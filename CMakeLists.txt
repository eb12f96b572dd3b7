cmake_minimum_required(VERSION 3.25)
project(probefield VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(PROBEFIELD_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PROBEFIELD_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(PROBEFIELD_BUILD_PYTHON "Build the pybind11 module" ON)
include(cmake/sanitize.cmake)

find_package(OpenImageIO 2.4 CONFIG REQUIRED)
# Imath (OpenEXR's half type, a dependency of OpenImageIO): probes are held as the half floats they are stored as.
find_package(Imath 3 CONFIG REQUIRED)
find_package(CGAL 5.5 CONFIG REQUIRED)
# Boost's headers (CGAL needs them too): Boost.Math's Student t quantile in occluders/.
find_package(Boost 1.66 REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(Eigen3 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenCVModules REQUIRED COMPONENTS core imgproc photo features2d calib3d imgcodecs)
# Debian's cpp-httplib (libcpp-httplib-dev) is a compiled library with a pkg-config file only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED cpp-httplib)

set(PF_WARNINGS -Wall -Wextra)
# GCC 12 reports -Wrestrict on plain std::string concatenation inside libstdc++ (GCC bug 105329),
# a false positive; every other warning stays on.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  list(APPEND PF_WARNINGS -Wno-restrict)
endif()

# Sources are found by folder so that each stage of the pipeline owns its files. Files ending in
# _cgal.cpp go to a separate library: CGAL forces -frounding-math on whatever compiles against it.
set(PF_ROOMS core io capture segment field direct occluders indirect render eval view export)
set(PF_SOURCES)
set(PF_CGAL_SOURCES)
set(PF_TEST_SOURCES)
foreach(room ${PF_ROOMS})
  file(GLOB room_cpp CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${room}/*.cpp)
  foreach(f ${room_cpp})
    if(f MATCHES "_test\\.cpp$")
      list(APPEND PF_TEST_SOURCES ${f})
    elseif(f MATCHES "_cgal\\.cpp$")
      list(APPEND PF_CGAL_SOURCES ${f})
    else()
      list(APPEND PF_SOURCES ${f})
    endif()
  endforeach()
endforeach()

add_library(probefield_cgal STATIC ${PF_CGAL_SOURCES})
target_include_directories(probefield_cgal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(probefield_cgal PRIVATE CGAL::CGAL PUBLIC Eigen3::Eigen)
target_compile_options(probefield_cgal PRIVATE ${PF_WARNINGS})

add_library(probefield_lib STATIC ${PF_SOURCES})
target_include_directories(probefield_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(probefield_lib
  PUBLIC probefield_cgal OpenImageIO::OpenImageIO Imath::Imath TBB::tbb Eigen3::Eigen nlohmann_json::nlohmann_json
         spdlog::spdlog fmt::fmt
  PRIVATE Boost::headers embree TinyGLTF::TinyGLTF ZLIB::ZLIB OpenCV::core OpenCV::imgproc OpenCV::photo OpenCV::features2d
          OpenCV::calib3d OpenCV::imgcodecs ${HTTPLIB_LINK_LIBRARIES})
target_compile_options(probefield_lib PRIVATE ${PF_WARNINGS})
# httplib.h is included by the probe server only; its flags (-DCPPHTTPLIB_OPENSSL_SUPPORT...) must match
# the Debian library's build, and stay off every other file.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/view/probe_server.cpp PROPERTIES COMPILE_OPTIONS "${HTTPLIB_CFLAGS}")
target_compile_definitions(probefield_lib PUBLIC PROBEFIELD_VERSION="${PROJECT_VERSION}")
# The JavaScript the report and viewer pages inline (third_party/vega, third_party/three).
include(cmake/report_assets.cmake)

# One translation unit per subcommand; each registers itself with the dispatcher in main.cpp.
file(GLOB PF_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/*.cpp)
list(FILTER PF_CLI_SOURCES EXCLUDE REGEX "_test\\.cpp$")
add_executable(probefield ${PF_CLI_SOURCES})
target_link_libraries(probefield PRIVATE probefield_lib CLI11::CLI11)
target_compile_options(probefield PRIVATE ${PF_WARNINGS})

if(PROBEFIELD_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  file(GLOB PF_TESTING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/testing/*.cpp)
  file(GLOB PF_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/*_test.cpp)
  # scripts/sanitize.sh leaves out the test files none of whose tests it runs (saves their compile).
  set(PROBEFIELD_TEST_EXCLUDE "" CACHE STRING "test files (names like render_test.cpp) left out of probefield_tests")
  foreach(skip ${PROBEFIELD_TEST_EXCLUDE})
    list(FILTER PF_TEST_SOURCES EXCLUDE REGEX "/${skip}$")
  endforeach()
  add_executable(probefield_tests ${PF_TEST_SOURCES} ${PF_CLI_TESTS} ${PF_TESTING_SOURCES})
  target_link_libraries(probefield_tests PRIVATE probefield_lib GTest::gtest GTest::gtest_main)
  target_compile_options(probefield_tests PRIVATE ${PF_WARNINGS})
  target_compile_definitions(probefield_tests PRIVATE
    PROBEFIELD_CLI="$<TARGET_FILE:probefield>"
    PROBEFIELD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(probefield_tests probefield)
  include(GoogleTest)
  gtest_discover_tests(probefield_tests DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "PROBEFIELD_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}")
endif()

if(PROBEFIELD_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  file(GLOB PF_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  if(PF_BENCH_SOURCES)
    add_executable(probefield_bench ${PF_BENCH_SOURCES})
    target_link_libraries(probefield_bench PRIVATE probefield_lib benchmark::benchmark)
    target_include_directories(probefield_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(probefield_bench PRIVATE PROBEFIELD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    target_compile_options(probefield_bench PRIVATE ${PF_WARNINGS})
  endif()
endif()

if(PROBEFIELD_FUZZ)
  add_subdirectory(fuzz)
endif()

if(PROBEFIELD_BUILD_PYTHON AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/python/CMakeLists.txt)
  add_subdirectory(src/python)
endif()
