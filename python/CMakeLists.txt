# The Python module `bulgekit` (docs/python.md): pybind11 over the C++ library,
# built into build/python/ beside its type stubs. NO_EXTRAS: no link-time
# optimisation (it would double the build time on two cores for a thin layer).
# Debian's pybind11 is built for Debian's interpreter; prefer it to any other
# python3 on the PATH (pyenv, a virtualenv without numpy).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(bulgekit_python MODULE NO_EXTRAS
  module.cpp bind_catalogue.cpp bind_project.cpp bind_scene.cpp bind_deformer.cpp bind_rebake.cpp)
set_target_properties(bulgekit_python PROPERTIES
  OUTPUT_NAME bulgekit
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(bulgekit_python PRIVATE bulgekit::bulgekit fmt::fmt)
target_compile_definitions(bulgekit_python PRIVATE BULGEKIT_VERSION="${PROJECT_VERSION}")
add_custom_command(TARGET bulgekit_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/bulgekit.pyi
          ${CMAKE_BINARY_DIR}/python/bulgekit.pyi)
add_custom_target(python DEPENDS bulgekit_python)
# The interpreter the module is built for, for its tests (tests/CMakeLists.txt).
set(BULGEKIT_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "python3 of the module")
