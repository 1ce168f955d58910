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
option(BULGEKIT_BENCH "Build the benchmarks" ON)
option(BULGEKIT_TESTS "Build the tests" ON)
option(BULGEKIT_FUZZ "Build the libFuzzer targets (clang only)" OFF)
option(BULGEKIT_PYTHON "Build the Python module (pybind11; docs/python.md)" ON)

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

# One library; its layers are kept apart by tests/layering_test.sh, not by targets.
file(GLOB BULGEKIT_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(bulgekit STATIC ${BULGEKIT_SOURCES} ${CMAKE_BINARY_DIR}/embedded_data.cpp
            ${CMAKE_BINARY_DIR}/embedded_web.cpp ${CMAKE_BINARY_DIR}/embedded_web_vendor.cpp)
add_library(bulgekit::bulgekit ALIAS bulgekit)
target_include_directories(bulgekit PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(bulgekit
  PUBLIC Threads::Threads
  PRIVATE fmt::fmt nlohmann_json::nlohmann_json tinygltf Eigen3::Eigen PkgConfig::CAIRO PkgConfig::HTTPLIB)
target_link_libraries(bulgekit PRIVATE PkgConfig::ASSIMP)

file(GLOB BULGE_TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/bulge/*.cpp)
add_executable(bulge ${BULGE_TOOL_SOURCES})
target_link_libraries(bulge PRIVATE bulgekit::bulgekit CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)

# The Python module links the static library into a shared object. It is left
# out of the sanitizer and fuzzing builds: an instrumented extension needs the
# sanitizer runtime preloaded into the interpreter.
if(BULGEKIT_PYTHON AND NOT BULGEKIT_SANITIZE AND NOT BULGEKIT_FUZZ)
  set_target_properties(bulgekit PROPERTIES POSITION_INDEPENDENT_CODE ON)
  add_subdirectory(python)
endif()

add_subdirectory(blender)

if(BULGEKIT_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BULGEKIT_BENCH AND NOT BULGEKIT_SANITIZE AND NOT BULGEKIT_FUZZ)
  add_subdirectory(bench)
endif()
if(BULGEKIT_FUZZ)
  add_subdirectory(fuzz)
endif()
