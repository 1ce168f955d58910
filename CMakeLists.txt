cmake_minimum_required(VERSION 3.25)
project(bulgekit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Several build trees (Release, sanitizers, fuzzing) compile the same sources:
# ccache shares what they have in common.
find_program(BULGEKIT_CCACHE ccache)
if(BULGEKIT_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${BULGEKIT_CCACHE})
endif()

option(BULGEKIT_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
# Tests, benchmarks and the Python module are built only when bulgekit is the
# top-level project, not when another project adds it with add_subdirectory.
option(BULGEKIT_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(BULGEKIT_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(BULGEKIT_FUZZ "Build the libFuzzer targets (clang only)" OFF)
option(BULGEKIT_PYTHON "Build the Python module (pybind11; docs/python.md)" ${PROJECT_IS_TOP_LEVEL})

add_compile_options(-Wall -Wextra)
if(BULGEKIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(BULGEKIT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# bulge import (src/import*.cpp) reads FBX, COLLADA and the rest through assimp.
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)

# Files compiled into the library so that the installed tool works alone.
function(bulgekit_embed symbol base out)
  set(files ${ARGN})
  set(deps "")
  foreach(f IN LISTS files)
    list(APPEND deps "${base}/${f}")
  endforeach()
  string(REPLACE ";" "\\;" files_arg "${files}")
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DOUT=${out} -DSYMBOL=${symbol} -DBASE=${base} "-DFILES=${files_arg}"
            -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
    DEPENDS ${deps} ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
    COMMENT "Embedding ${symbol}")
endfunction()

bulgekit_embed(dataFiles ${PROJECT_SOURCE_DIR}/data ${CMAKE_BINARY_DIR}/embedded_data.cpp bulge_types)
file(GLOB_RECURSE BULGEKIT_WEB_FILES RELATIVE ${PROJECT_SOURCE_DIR}/web CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/web/*)
set(BULGEKIT_WEB_VENDOR "")
# three.js is installed from npm by scripts/setup.sh and shipped inside the
# binary; three.module.js imports three.core.js, so both go.
foreach(vendor_file three.module.js three.core.js)
  if(EXISTS ${PROJECT_SOURCE_DIR}/node_modules/three/build/${vendor_file})
    configure_file(${PROJECT_SOURCE_DIR}/node_modules/three/build/${vendor_file}
                   ${CMAKE_BINARY_DIR}/web_vendor/vendor/${vendor_file} COPYONLY)
    list(APPEND BULGEKIT_WEB_VENDOR vendor/${vendor_file})
  endif()
endforeach()
bulgekit_embed(webFiles ${PROJECT_SOURCE_DIR}/web ${CMAKE_BINARY_DIR}/embedded_web.cpp ${BULGEKIT_WEB_FILES})
if(BULGEKIT_WEB_VENDOR)
  bulgekit_embed(webVendorFiles ${CMAKE_BINARY_DIR}/web_vendor ${CMAKE_BINARY_DIR}/embedded_web_vendor.cpp
                 ${BULGEKIT_WEB_VENDOR})
else()
  bulgekit_embed(webVendorFiles ${PROJECT_SOURCE_DIR}/cmake ${CMAKE_BINARY_DIR}/embedded_web_vendor.cpp)
endif()

# The library, one target per layer (README.md, "Layers"; the layering test
# tests/tree/layering_test.sh checks the includes). Each list is one file per
# line; a src/*.cpp that is in no list stops the configure (below).
set(BULGEKIT_FORMAT_SOURCES
  src/catalogue.cpp
  src/catalogue_json.cpp
  src/diagnostic.cpp
  src/editing.cpp
  src/embedded.cpp
  src/file_io.cpp
  src/format.cpp
  src/format_splice.cpp
  src/format_messages.cpp
  src/format_write.cpp
  src/linear_algebra.cpp
  src/posix_file.cpp
  src/profile.cpp
  src/project.cpp
  src/project_errlog.cpp
  src/quoting.cpp
  src/thread_pool.cpp
)
set(BULGEKIT_DEFORMER_SOURCES
  src/deformer_amounts.cpp
  src/deformer_bind.cpp
  src/deformer_buffer.cpp
  src/deformer_field.cpp
  src/deformer_frame.cpp
  src/deformer_joints.cpp
  src/deformer_kernels.cpp
  src/deformer_kernels_avx2.cpp
  src/deformer_kernels_avx512.cpp
  src/deformer_pieces.cpp
  src/deformer_sort.cpp
  src/deformer_triangles.cpp
)
set(BULGEKIT_SCENE_SOURCES
  src/bake_runtime.cpp
  src/character.cpp
  src/journal.cpp
  src/journal_files.cpp
  src/journal_record.cpp
  src/journal_recovery.cpp
  src/merge.cpp
  src/provenance.cpp
  src/rebake.cpp
  src/references.cpp
  src/scene.cpp
  src/scene_accessor.cpp
  src/scene_animation.cpp
  src/scene_bulge.cpp
  src/scene_check.cpp
  src/scene_demo.cpp
  src/scene_file_access.cpp
  src/scene_json.cpp
  src/scene_precheck.cpp
  src/scene_primitive.cpp
  src/scene_save.cpp
  src/scene_skins.cpp
  src/scene_uri.cpp
  src/scene_weights.cpp
  src/scene_write.cpp
  src/scene_deformed.cpp
)
set(BULGEKIT_PICTURES_SOURCES
  src/demo.cpp
  src/plot.cpp
  src/plot_draw.cpp
  src/render.cpp
  src/render_compare.cpp
  src/render_raster.cpp
  src/scene_render.cpp
)
set(BULGEKIT_SERVER_SOURCES
  src/server.cpp
  src/server_bulges.cpp
  src/server_catalogue.cpp
  src/server_gate.cpp
  src/server_http.cpp
  src/server_preview.cpp
  src/server_preview_api.cpp
  src/server_project.cpp
  src/server_routes.cpp
  src/server_sections.cpp
)
set(BULGEKIT_IMPORT_SOURCES
  src/import.cpp
  src/import_animation.cpp
  src/import_build.cpp
  src/import_materials.cpp
)
set(BULGEKIT_LAYERS format deformer scene pictures server import)

file(GLOB BULGEKIT_ALL_SOURCES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src/*.cpp)
foreach(source IN LISTS BULGEKIT_ALL_SOURCES)
  set(listed FALSE)
  foreach(layer IN LISTS BULGEKIT_LAYERS)
    string(TOUPPER ${layer} upper)
    if(source IN_LIST BULGEKIT_${upper}_SOURCES)
      set(listed TRUE)
    endif()
  endforeach()
  if(NOT listed)
    message(FATAL_ERROR "${source} is in no layer: add it to one of the BULGEKIT_*_SOURCES lists")
  endif()
endforeach()

include(GNUInstallDirs)
# The Python module links the static libraries into a shared object.
set(BULGEKIT_WITH_PYTHON OFF)
if(BULGEKIT_PYTHON AND NOT BULGEKIT_SANITIZE AND NOT BULGEKIT_FUZZ)
  set(BULGEKIT_WITH_PYTHON ON)
endif()
foreach(layer IN LISTS BULGEKIT_LAYERS)
  string(TOUPPER ${layer} upper)
  add_library(bulgekit_${layer} STATIC ${BULGEKIT_${upper}_SOURCES})
  add_library(bulgekit::${layer} ALIAS bulgekit_${layer})
  set_target_properties(bulgekit_${layer} PROPERTIES EXPORT_NAME ${layer})
  if(BULGEKIT_WITH_PYTHON)
    set_target_properties(bulgekit_${layer} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
  target_include_directories(bulgekit_${layer}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  # Header-only libraries are needed to compile bulgekit, not to link it.
  target_link_libraries(bulgekit_${layer} PRIVATE fmt::fmt $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
endforeach()
target_sources(bulgekit_format PRIVATE ${CMAKE_BINARY_DIR}/embedded_data.cpp)
target_sources(bulgekit_server PRIVATE ${CMAKE_BINARY_DIR}/embedded_web.cpp
                                       ${CMAKE_BINARY_DIR}/embedded_web_vendor.cpp)
target_link_libraries(bulgekit_format PUBLIC Threads::Threads)
target_link_libraries(bulgekit_deformer PUBLIC bulgekit_format PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen>)
target_link_libraries(bulgekit_scene PUBLIC bulgekit_deformer PRIVATE tinygltf)
target_link_libraries(bulgekit_pictures PUBLIC bulgekit_scene PRIVATE PkgConfig::CAIRO)
target_link_libraries(bulgekit_server PUBLIC bulgekit_scene PRIVATE PkgConfig::HTTPLIB)
# bulge import (src/import*.cpp) reads FBX, COLLADA and the rest through assimp.
target_link_libraries(bulgekit_import PUBLIC bulgekit_scene PRIVATE tinygltf PkgConfig::ASSIMP)

# Every layer.
add_library(bulgekit INTERFACE)
add_library(bulgekit::bulgekit ALIAS bulgekit)
foreach(layer IN LISTS BULGEKIT_LAYERS)
  target_link_libraries(bulgekit INTERFACE bulgekit_${layer})
endforeach()

file(GLOB BULGE_TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/bulge/*.cpp)
add_executable(bulge ${BULGE_TOOL_SOURCES})
target_link_libraries(bulge PRIVATE bulgekit::bulgekit CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)

# The package: find_package(bulgekit CONFIG) from an install prefix
# (examples/CMakeLists.txt; cmake/bulgekitConfig.cmake.in).
include(CMakePackageConfigHelpers)
set(BULGEKIT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/bulgekit)
list(TRANSFORM BULGEKIT_LAYERS PREPEND bulgekit_ OUTPUT_VARIABLE BULGEKIT_LAYER_TARGETS)
install(TARGETS ${BULGEKIT_LAYER_TARGETS} bulgekit EXPORT bulgekitTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS bulge RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/bulgekit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT bulgekitTargets NAMESPACE bulgekit:: DESTINATION ${BULGEKIT_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/bulgekitConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/bulgekitConfig.cmake INSTALL_DESTINATION ${BULGEKIT_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/bulgekitConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/bulgekitConfig.cmake ${CMAKE_BINARY_DIR}/bulgekitConfigVersion.cmake
        DESTINATION ${BULGEKIT_CMAKE_DIR})

# The Python module is left out of the sanitizer and fuzzing builds: an
# instrumented extension needs the sanitizer runtime preloaded into the interpreter.
if(BULGEKIT_WITH_PYTHON)
  add_subdirectory(python)
endif()

# The Blender add-on's zip is this project's own artifact, not a library's.
if(PROJECT_IS_TOP_LEVEL)
  add_subdirectory(blender)
endif()

if(BULGEKIT_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BULGEKIT_BENCH AND NOT BULGEKIT_SANITIZE AND NOT BULGEKIT_FUZZ)
  add_subdirectory(bench)
endif()
if(BULGEKIT_FUZZ AND PROJECT_IS_TOP_LEVEL)
  add_subdirectory(fuzz)
endif()
