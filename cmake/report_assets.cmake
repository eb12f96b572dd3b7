# Compiles third_party/vega/*.min.js into probefield_lib (src/eval/report_assets.h) so that
# `probefield report` writes a self-contained page without reading files at run time.
set(PF_REPORT_ASSET_DIR ${PROJECT_SOURCE_DIR}/third_party/vega)
set(PF_REPORT_ASSET_FILES vega.min.js vega-lite.min.js vega-embed.min.js)
set(PF_REPORT_ASSET_CPP ${CMAKE_BINARY_DIR}/generated/report_assets.cpp)
set(pf_asset_deps)
foreach(f ${PF_REPORT_ASSET_FILES})
  list(APPEND pf_asset_deps ${PF_REPORT_ASSET_DIR}/${f})
endforeach()
string(REPLACE ";" "," pf_asset_list "${PF_REPORT_ASSET_FILES}")
add_custom_command(OUTPUT ${PF_REPORT_ASSET_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${PF_REPORT_ASSET_CPP} -DDIR=${PF_REPORT_ASSET_DIR} -DFILES=${pf_asset_list}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_report_assets.cmake
  DEPENDS ${pf_asset_deps} ${PROJECT_SOURCE_DIR}/cmake/embed_report_assets.cmake
  COMMENT "embedding the report's Vega-Lite bundle")
target_sources(probefield_lib PRIVATE ${PF_REPORT_ASSET_CPP})

# The report's bounding-mesh section needs the indirect part (issue [4]); re-evaluated whenever the
# source globs re-run CMake (a new src/indirect file does).
if(EXISTS ${PROJECT_SOURCE_DIR}/src/indirect/indirect_light.h)
  set(pf_has_indirect 1)
else()
  set(pf_has_indirect 0)
endif()
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/eval/report_indirect.cpp PROPERTIES
  COMPILE_DEFINITIONS PF_REPORT_HAS_INDIRECT=${pf_has_indirect})
