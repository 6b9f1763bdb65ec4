# The agent host executable: configuration (TOML + command line), the mission clock, the bus
# inbox, and the wiring of the e-puck link, the hybrid controller and the bus.
find_package(tomlplusplus REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

# Everything but the bus session and the loop, so it is unit-testable without Zenoh.
add_library(agent_app STATIC
  src/config.cpp
  src/cli.cpp
  src/log.cpp
  src/bus_inbox.cpp
  src/obs_outbox.cpp)
target_include_directories(agent_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(agent_app PUBLIC agent_control mas_protocol tomlplusplus::tomlplusplus CLI11::CLI11)

if(TARGET agent_bus AND TARGET agent_link)
  add_executable(agent_host src/main.cpp src/agent.cpp src/ir_calibration.cpp)
  target_link_libraries(agent_host PRIVATE agent_app agent_link agent_bus)
  target_sources(agent_host PRIVATE src/clock_sync.cpp)  # the clock offset to the state server
else()
  message(STATUS "agent_host: the bus binding (agent_bus) or the link is not configured: executable skipped")
endif()

file(GLOB AGENT_APP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
add_executable(agent_app_tests ${AGENT_APP_TESTS})
target_link_libraries(agent_app_tests PRIVATE agent_app GTest::gtest_main)
target_compile_definitions(agent_app_tests PRIVATE
  AGENT_EXAMPLE_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/../config/agent.example.toml")
gtest_discover_tests(agent_app_tests)

# End-to-end test of the executable: the firmware core behind a pty (link test fixture) and a
# real Zenoh session on a free loopback port.
if(TARGET agent_host AND TARGET epuck_fw_host)
  find_package(Threads REQUIRED)
  add_executable(agent_host_e2e_tests tests/e2e_agent_host.cpp tests/e2e_device_wait.cpp tests/e2e_stale_pose.cpp
    tests/e2e_forged_map.cpp ../link/tests/pty_robot.cpp)
  target_include_directories(agent_host_e2e_tests PRIVATE ../link/tests)
  target_link_libraries(agent_host_e2e_tests PRIVATE agent_bus mas_protocol epuck_fw_host ${UTIL_LIB}
    Threads::Threads GTest::gtest_main)
  target_compile_definitions(agent_host_e2e_tests PRIVATE AGENT_HOST_BIN="$<TARGET_FILE:agent_host>")
  add_dependencies(agent_host_e2e_tests agent_host)
  gtest_discover_tests(agent_host_e2e_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)
endif()
