# agent_control: the per-robot controller library (pure logic, no I/O): Braitenberg avoidance,
# potential-field planner, heading control, camera target detection and the hybrid controller.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)

add_library(agent_control STATIC
  src/types.cpp
  src/geometry.cpp
  src/map_view.cpp
  src/braitenberg.cpp
  src/charge.cpp
  src/geodesic.cpp
  src/planner.cpp
  src/planner_kernel_portable.cpp
  src/heading_control.cpp
  src/target_detector.cpp
  src/stuck_detector.cpp
  src/escape.cpp
  src/hybrid_controller.cpp)
target_include_directories(agent_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(agent_control PUBLIC Eigen3::Eigen ${OpenCV_LIBS})
target_include_directories(agent_control SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

# The planner kernel: a portable build (baseline x86-64 = SSE2, or any other architecture) and,
# on x86-64, an AVX2+FMA build of the same source chosen at run time by CPUID. No -march=native:
# the binary must also run on older CI runners and other lab machines.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(agent_control PRIVATE src/planner_kernel_avx2.cpp)
  set_source_files_properties(src/planner_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  target_compile_definitions(agent_control PRIVATE AGENT_CONTROL_HAVE_AVX2_KERNEL=1)
endif()
# Floating-point contraction stays off in the portable kernel so it is a bit-stable reference.
set_source_files_properties(src/planner_kernel_portable.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

if(BUILD_TESTING OR NOT DEFINED BUILD_TESTING)
  file(GLOB AGENT_CONTROL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cpp)
  add_executable(agent_control_tests ${AGENT_CONTROL_TESTS})
  target_link_libraries(agent_control_tests PRIVATE agent_control GTest::gtest_main)
  gtest_discover_tests(agent_control_tests DISCOVERY_TIMEOUT 30)
endif()
