# Debian's per-module OpenCV -dev packages ship no OpenCVConfig.cmake (only the big libopencv-dev does),
# so locate the headers and the module libraries directly and make imported targets OpenCV::<module>.
find_path(OpenCVModules_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
set(OpenCVModules_FOUND TRUE)
foreach(module ${OpenCVModules_FIND_COMPONENTS})
  find_library(OpenCVModules_${module}_LIBRARY opencv_${module})
  if(NOT OpenCVModules_${module}_LIBRARY OR NOT OpenCVModules_INCLUDE_DIR)
    set(OpenCVModules_FOUND FALSE)
    if(OpenCVModules_FIND_REQUIRED)
      message(FATAL_ERROR "OpenCV module ${module} not found (install libopencv-${module}-dev)")
    endif()
  elseif(NOT TARGET OpenCV::${module})
    add_library(OpenCV::${module} UNKNOWN IMPORTED)
    # SYSTEM: OpenCV 4.6 headers emit C++20 deprecation warnings that are not ours to fix.
    set_target_properties(OpenCV::${module} PROPERTIES
      IMPORTED_LOCATION ${OpenCVModules_${module}_LIBRARY}
      INTERFACE_SYSTEM_INCLUDE_DIRECTORIES ${OpenCVModules_INCLUDE_DIR}
      INTERFACE_INCLUDE_DIRECTORIES ${OpenCVModules_INCLUDE_DIR})
  endif()
endforeach()
