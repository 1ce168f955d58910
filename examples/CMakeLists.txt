# A program built against an installed bulgekit:
#   cmake --install build --prefix /opt/bulgekit
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/opt/bulgekit
#   cmake --build build-examples && build-examples/deform_frame
# (tests/package/ builds it this way in `make test`). examples/three/ is a web
# page, not part of this build.
cmake_minimum_required(VERSION 3.25)
project(bulgekit_examples LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(bulgekit CONFIG REQUIRED)

add_executable(deform_frame deform_frame.cpp)
target_link_libraries(deform_frame PRIVATE bulgekit::bulgekit)
