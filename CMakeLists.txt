# Thin installer, no compiler: installs the pure-Python package into <prefix>'s site-packages
# and the shipped URDFs into <prefix>/share/underactuated/robots; ctest runs the test suite.
#   cmake -S . -B build && cmake --install build --prefix P && ctest --test-dir build
cmake_minimum_required(VERSION 3.16)
project(underactuated VERSION 0.1.0 LANGUAGES NONE)

find_package(Python3 REQUIRED COMPONENTS Interpreter)
# site-packages relative to the prefix, e.g. lib/python3.11/site-packages
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "import sysconfig; print(sysconfig.get_path('purelib', vars={'base': '', 'platbase': ''}).lstrip('/'))"
  OUTPUT_VARIABLE UNDERACTUATED_PYTHON_SITE
  OUTPUT_STRIP_TRAILING_WHITESPACE
  COMMAND_ERROR_IS_FATAL ANY)

install(DIRECTORY underactuated DESTINATION "${UNDERACTUATED_PYTHON_SITE}"
        PATTERN "__pycache__" EXCLUDE PATTERN "*.pyc" EXCLUDE)
install(DIRECTORY robots/ DESTINATION share/underactuated/robots
        FILES_MATCHING PATTERN "*.urdf" PATTERN "*.json" PATTERN "README.md")

enable_testing()
add_test(NAME pytest
         COMMAND "${Python3_EXECUTABLE}" -m pytest -q "${CMAKE_CURRENT_SOURCE_DIR}/tests"
         WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}")
