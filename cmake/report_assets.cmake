# Compiles text files into probefield_lib so that the pages the CLI writes are self-contained
# without reading files at run time (cmake/embed_assets.cmake does the work):
#  - report_asset(name): third_party/vega/*.min.js for `probefield report` (src/eval/report_assets.h);
#  - viewer_asset(name): third_party/three and the viewer's own page sources for `probefield view`
#    (src/view/viewer_assets.h);
#  - export_asset(name): the Blender rig script of `probefield export --blender` (src/export/export_assets.h).
function(pf_embed_assets func header out)
  set(files ${ARGN})
  string(REPLACE ";" "," file_list "${files}")
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DOUT=${out} -DFUNC=${func} -DHEADER=${header} -DFILES=${file_list}
            -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
    DEPENDS ${files} ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
    COMMENT "embedding ${func} files")
  target_sources(probefield_lib PRIVATE ${out})
  # Each generated file names its arrays kAsset0, kAsset1, ...: never one unity batch with another.
  set_source_files_properties(${out} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
endfunction()

set(pf_vega ${PROJECT_SOURCE_DIR}/third_party/vega)
pf_embed_assets(report_asset eval/report_assets.h ${CMAKE_BINARY_DIR}/generated/report_assets.cpp
  ${pf_vega}/vega.min.js ${pf_vega}/vega-lite.min.js ${pf_vega}/vega-embed.min.js)
set(pf_three ${PROJECT_SOURCE_DIR}/third_party/three)
pf_embed_assets(viewer_asset view/viewer_assets.h ${CMAKE_BINARY_DIR}/generated/viewer_assets.cpp
  ${pf_three}/three.core.js ${pf_three}/three.module.js ${pf_three}/OrbitControls.js
  ${PROJECT_SOURCE_DIR}/src/view/viewer.js ${PROJECT_SOURCE_DIR}/src/view/viewer.css)
pf_embed_assets(export_asset export/export_assets.h ${CMAKE_BINARY_DIR}/generated/export_assets.cpp
  ${PROJECT_SOURCE_DIR}/src/export/probefield_rig.py)
