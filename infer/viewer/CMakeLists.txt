# infer/viewer: the browser viewer's static page. Every build bundles viewer.js (with three.js
# and pipeline.js) with esbuild into PROJECT_BINARY_DIR/viewer/viewer.bundle.js and copies the
# page and onnxruntime-web's wasm build beside it (build.cmake). The npm packages come from
# scripts/setup_viewer.sh; without them the build says so and `posemend view` reports what is
# missing. `posemend view` finds the folder through the POSEMEND_VIEWER_DIR compile definition
# (cli/CMakeLists.txt), or the environment variable of that name.
find_program(POSEMEND_NODE node)
set(POSEMEND_VIEWER_OUT "${PROJECT_BINARY_DIR}/viewer")
add_custom_target(posemend_viewer ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DOUT=${POSEMEND_VIEWER_OUT} -DNODE=${POSEMEND_NODE}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/build.cmake
  COMMENT "Bundling the viewer into ${POSEMEND_VIEWER_OUT}"
  VERBATIM)
set_target_properties(posemend_viewer PROPERTIES POSEMEND_VIEWER_OUT "${POSEMEND_VIEWER_OUT}")
