# Builds the viewer page (cmake -P; see CMakeLists.txt): bundle.mjs runs esbuild. Inputs: SRC (infer/viewer), OUT (the
# page folder), NODE (node, or NODE-NOTFOUND). Writes OUT/index.html, style.css,
# viewer.bundle.js and vendor/ (onnxruntime-web's UMD wasm build and its wasm files); without
# the npm packages it writes OUT/NOT_BUILT.txt saying what to run instead.
set(modules "${SRC}/node_modules")
set(vendor_files
  "onnxruntime-web/dist/ort.wasm.min.js"
  "onnxruntime-web/dist/ort-wasm-simd-threaded.mjs"
  "onnxruntime-web/dist/ort-wasm-simd-threaded.wasm")
set(missing "")
if(NOT NODE)
  string(APPEND missing " node")
endif()
foreach(f "esbuild/package.json" "three/package.json" ${vendor_files})
  if(NOT EXISTS "${modules}/${f}")
    string(APPEND missing " node_modules/${f}")
  endif()
endforeach()
file(MAKE_DIRECTORY "${OUT}")
if(missing)
  file(REMOVE "${OUT}/viewer.bundle.js")
  file(WRITE "${OUT}/NOT_BUILT.txt"
    "The viewer is not built: missing${missing} in ${SRC}.\nRun scripts/setup_viewer.sh, then build again.\n")
  message(STATUS "viewer: not built (missing${missing}); run scripts/setup_viewer.sh and build again")
  return()
endif()
file(REMOVE "${OUT}/NOT_BUILT.txt")
execute_process(
  COMMAND "${NODE}" "${SRC}/bundle.mjs" "${OUT}"
  WORKING_DIRECTORY "${SRC}"
  RESULT_VARIABLE rc
  OUTPUT_VARIABLE out
  ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT err STREQUAL "")
  message(FATAL_ERROR "viewer: esbuild failed or warned (status ${rc}):\n${out}${err}")
endif()
foreach(f index.html style.css)
  file(COPY_FILE "${SRC}/${f}" "${OUT}/${f}" ONLY_IF_DIFFERENT)
endforeach()
file(MAKE_DIRECTORY "${OUT}/vendor")
foreach(f ${vendor_files})
  get_filename_component(name "${f}" NAME)
  file(COPY_FILE "${modules}/${f}" "${OUT}/vendor/${name}" ONLY_IF_DIFFERENT)
endforeach()
