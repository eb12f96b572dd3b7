# The `probefield` Python package: a pybind11 extension (probefield._core) over probefield_lib plus
# the pure-Python parts in python/probefield. The build tree holds an importable package in
# ${CMAKE_BINARY_DIR}/python (PYTHONPATH=build/python); `cmake --install` copies it to
# ${PROBEFIELD_PYTHON_INSTALL_DIR}.
set(PYBIND11_FINDPYTHON ON)
# The python3 first on PATH may be an interpreter without numpy: prefer Debian's unless told otherwise.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

set(PF_PY_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/probefield)
# NO_EXTRAS: no LTO (the static library it links is not LTO-built, so it would gain nothing).
pybind11_add_module(probefield_python NO_EXTRAS module.cpp)
set_target_properties(probefield_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${PF_PY_PACKAGE_DIR})
target_link_libraries(probefield_python PRIVATE probefield_lib)
target_compile_options(probefield_python PRIVATE ${PF_WARNINGS})

# Pure-Python files are copied next to the extension (rebuilt when they change).
file(GLOB PF_PY_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/probefield/*.py)
set(PF_PY_COPIES)
foreach(src ${PF_PY_SOURCES})
  get_filename_component(name ${src} NAME)
  add_custom_command(OUTPUT ${PF_PY_PACKAGE_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src} ${PF_PY_PACKAGE_DIR}/${name}
    DEPENDS ${src} COMMENT "python package: ${name}")
  list(APPEND PF_PY_COPIES ${PF_PY_PACKAGE_DIR}/${name})
endforeach()
add_custom_target(probefield_python_files ALL DEPENDS ${PF_PY_COPIES})
add_dependencies(probefield_python probefield_python_files)

# Debian's interpreter looks in lib/python3.X/dist-packages under /usr/local; others in site-packages.
if(Python_SITEARCH MATCHES "dist-packages")
  set(pf_py_default lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages)
else()
  set(pf_py_default lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
endif()
set(PROBEFIELD_PYTHON_INSTALL_DIR ${pf_py_default} CACHE STRING "where cmake --install puts the probefield package")
install(TARGETS probefield_python LIBRARY DESTINATION ${PROBEFIELD_PYTHON_INSTALL_DIR}/probefield)
install(FILES ${PF_PY_SOURCES} DESTINATION ${PROBEFIELD_PYTHON_INSTALL_DIR}/probefield)

if(PROBEFIELD_BUILD_TESTS)
  # pytest with the same interpreter the module was built for, one ctest entry per test file: ctest
  # runs them in parallel and reports each file's time (the viewer's CI share is read off it). A file
  # that collects no test exits 5, which ctest reports as a failure: nothing is hidden.
  file(GLOB pf_py_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/tests/test_*.py)
  foreach(test_file ${pf_py_tests})
    get_filename_component(test_name ${test_file} NAME_WE)
    add_test(NAME python_${test_name}
      COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test_file})
    set_tests_properties(python_${test_name} PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PROBEFIELD_BUILD_DIR=${CMAKE_BINARY_DIR};PROBEFIELD_CLI=$<TARGET_FILE:probefield>;PROBEFIELD_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      TIMEOUT 1200)
  endforeach()
endif()
