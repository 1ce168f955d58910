find_package(GTest REQUIRED)
find_package(rapidcheck REQUIRED)
include(GoogleTest)

# Helpers shared by the C++ tests (paths to tests/data, text utilities).
file(GLOB TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(bulgekit_test_support STATIC ${TEST_SUPPORT_SOURCES})
target_include_directories(bulgekit_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(bulgekit_test_support PUBLIC
  BULGEKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BULGEKIT_BINARY_DIR="${PROJECT_BINARY_DIR}"
  BULGE_EXECUTABLE="$<TARGET_FILE:bulge>")
target_link_libraries(bulgekit_test_support PUBLIC bulgekit::bulgekit GTest::gtest rapidcheck PkgConfig::CAIRO)

# One executable per test file, so that one part's tests build and fail alone.
file(GLOB UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source IN LISTS UNIT_TESTS)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE bulgekit_test_support GTest::gtest_main rapidcheck
                        fmt::fmt nlohmann_json::nlohmann_json)
  add_dependencies(${name} bulge)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# Command-line tests: each script drives the real `bulge` binary.
file(GLOB CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_test.sh)
foreach(script IN LISTS CLI_TESTS)
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${script})
  # Exit 77: skipped, with the reason printed (a test that needs a service that cannot start).
  set_tests_properties(cli.${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 ENVIRONMENT
    "BULGE=$<TARGET_FILE:bulge>;SOURCE_DIR=${PROJECT_SOURCE_DIR};WORK_ROOT=${CMAKE_CURRENT_BINARY_DIR}/cli-work")
endforeach()

# Checks on the source tree itself (layering, formatting).
file(GLOB TREE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tree/*_test.sh)
foreach(script IN LISTS TREE_TESTS)
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME tree.${name} COMMAND bash ${script} ${PROJECT_SOURCE_DIR})
endforeach()

# The Python module's tests (pytest, with Debian's python3 that the module is
# built for), when the module is built.
if(TARGET bulgekit_python)
  add_test(NAME python.pytest
           COMMAND ${BULGEKIT_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.pytest PROPERTIES TIMEOUT 600 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;BULGE=$<TARGET_FILE:bulge>;SOURCE_DIR=${PROJECT_SOURCE_DIR};WORK_ROOT=${CMAKE_CURRENT_BINARY_DIR}/python-work")
endif()

# The installed package (tests/package/): `cmake --install` into a prefix of
# this build tree, then small projects configured against it with find_package.
set(BULGEKIT_PACKAGE_FLAGS "")
if(BULGEKIT_SANITIZE)
  set(BULGEKIT_PACKAGE_FLAGS "-fsanitize=address,undefined")
endif()
set(BULGEKIT_PACKAGE_ENVIRONMENT
  "PACKAGE_PREFIX=${CMAKE_CURRENT_BINARY_DIR}/package-work/prefix"
  "SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "WORK_ROOT=${CMAKE_CURRENT_BINARY_DIR}/package-work"
  "CXX=${CMAKE_CXX_COMPILER}"
  "CXX_FLAGS=${BULGEKIT_PACKAGE_FLAGS}"
  "LAUNCHER=${BULGEKIT_CCACHE}")
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/package-work)
add_test(NAME package.install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/install.sh ${PROJECT_BINARY_DIR})
set_tests_properties(package.install PROPERTIES FIXTURES_SETUP bulgekit_package)
foreach(name example format_only)
  add_test(NAME package.${name} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/${name}_test.sh)
  set_tests_properties(package.${name} PROPERTIES FIXTURES_REQUIRED bulgekit_package)
endforeach()
set_tests_properties(package.install package.example package.format_only PROPERTIES
  TIMEOUT 600 ENVIRONMENT "${BULGEKIT_PACKAGE_ENVIRONMENT}")
