# Top-level C++ build: the C++ protocol codec and the agent host (which builds the Rust zenoh
# binding through cargo). The firmware has its own Makefile (firmware/epuck_dspic).
cmake_minimum_required(VERSION 3.25)
project(epuck_mas LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(MasPybind11)

enable_testing()
find_package(GTest REQUIRED)
include(GoogleTest)

set(MAS_VECTORS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/protocol/vectors)
set(MAS_PYTHON_OUT ${CMAKE_BINARY_DIR}/python)

add_subdirectory(protocol/cpp)
add_subdirectory(host/agent_host)
add_subdirectory(sim/hil_stub/native)
