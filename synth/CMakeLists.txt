# synth: expressive animation from phones and the learned models (README.md).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs)
# The preview's renderer: OpenGL ES 3 through EGL (Mesa; surfaceless, no display needed).
pkg_check_modules(GLES REQUIRED IMPORTED_TARGET egl glesv2)

# The viewer page (synth/viewer.h): three.js and viewer/viewer.js bundled by esbuild, both npm
# packages in .tools/ (./facemo installs them), then embedded in the library as C++ string chunks.
set(FACEMO_NODE_MODULES "${CMAKE_SOURCE_DIR}/.tools/node_modules" CACHE PATH
    "npm packages the build uses (three, esbuild: the synthesis viewer)")
set(viewer_page ${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cc)
set(viewer_basis ${CMAKE_CURRENT_BINARY_DIR}/viewer_basis.cc)
set(viewer_bundle ${CMAKE_CURRENT_BINARY_DIR}/viewer.bundle.js)
set(viewer_sources ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.html
    ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.js ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed.cmake)
find_program(FACEMO_NODE node)
if(FACEMO_NODE AND EXISTS "${FACEMO_NODE_MODULES}/.bin/esbuild" AND
   EXISTS "${FACEMO_NODE_MODULES}/three/package.json")
  set(basis_dir ${FACEMO_NODE_MODULES}/three/examples/jsm/libs/basis)
  add_custom_command(OUTPUT ${viewer_basis}
    COMMAND ${FACEMO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed_basis.cjs ${basis_dir}
            ${viewer_basis}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed_basis.cjs ${basis_dir}/basis_transcoder.js
            ${basis_dir}/basis_transcoder.wasm
    COMMENT "Embedding three.js's Basis Universal transcoder (KTX2 textures in the viewer)")
  add_custom_command(OUTPUT ${viewer_page}
    COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${FACEMO_NODE_MODULES}
            ${FACEMO_NODE_MODULES}/.bin/esbuild ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.js
            --bundle --format=iife --minify --legal-comments=eof --target=es2020 --log-level=warning
            --define:import.meta.url=document.baseURI
            --outfile=${viewer_bundle}
    COMMAND ${CMAKE_COMMAND} -DTEMPLATE=${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.html
            -DBUNDLE=${viewer_bundle} -DOUT=${viewer_page} -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed.cmake
    DEPENDS ${viewer_sources} ${FACEMO_NODE_MODULES}/three/package.json
    COMMENT "Bundling the synthesis viewer (three.js, esbuild)")
else()
  message(WARNING "three.js and esbuild are not in ${FACEMO_NODE_MODULES} (./facemo installs "
                  "them): facemo-synth will write no viewer")
  add_custom_command(OUTPUT ${viewer_page} ${viewer_basis}
    COMMAND ${CMAKE_COMMAND} -DOUT=${viewer_page} -DBASIS_OUT=${viewer_basis}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed.cmake
    DEPENDS ${viewer_sources})
endif()

facemo_add_library(synth
  SOURCES face_fit.cc face_outputs.cc frames.cc lip_seal.cc marker_placement.cc obj_head.cc preview.cc quality.cc
    retarget.cc
    retarget_recovery.cc stage.cc synthesis.cc
    render_gl.cc viewer.cc ${viewer_page} ${viewer_basis}
  DEPS facemo::learn opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::GLES)
facemo_add_executable(synth SOURCES tools/synth_main.cc DEPS facemo::synth)
# The face used when none is given (fixtures/face/default-face.glb, made by facemo-fixture).
target_compile_definitions(facemo-synth PRIVATE
  FACEMO_DEFAULT_FACE="${CMAKE_SOURCE_DIR}/fixtures/face/default-face.glb")
facemo_add_executable(face SOURCES tools/face_main.cc DEPS facemo::synth)
facemo_add_executable(retarget SOURCES tools/retarget_main.cc DEPS facemo::synth)
