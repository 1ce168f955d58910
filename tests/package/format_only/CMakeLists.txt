# tests/package/format_only_test.sh: one program on bulgekit::format alone,
# and a control on bulgekit::pictures.
cmake_minimum_required(VERSION 3.25)
project(bulgekit_format_only LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(bulgekit CONFIG REQUIRED)
add_executable(format_only format_only.cpp)
target_link_libraries(format_only PRIVATE bulgekit::format)
add_executable(pictures_control pictures_control.cpp)
target_link_libraries(pictures_control PRIVATE bulgekit::pictures)
