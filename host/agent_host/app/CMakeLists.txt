# The agent host executable: configuration (TOML + command line), the mission clock, and the
# wiring of the e-puck link, the hybrid controller and the bus.
find_package(tomlplusplus REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

add_library(agent_app STATIC
  src/config.cpp
  src/cli.cpp)
target_include_directories(agent_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(agent_app PUBLIC agent_control tomlplusplus::tomlplusplus CLI11::CLI11)

file(GLOB AGENT_APP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
add_executable(agent_app_tests ${AGENT_APP_TESTS})
target_link_libraries(agent_app_tests PRIVATE agent_app GTest::gtest_main)
target_compile_definitions(agent_app_tests PRIVATE
  AGENT_EXAMPLE_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/../config/agent.example.toml")
gtest_discover_tests(agent_app_tests)
