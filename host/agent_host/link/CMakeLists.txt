# e-puck link (serial port, client, supervision) and its tests. The hardware-in-the-loop tests
# run the firmware core (firmware/epuck_dspic host port) behind a pty.
add_library(agent_link STATIC
  src/serial_port.cpp
  src/epuck_client.cpp
  src/link.cpp)
target_include_directories(agent_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(agent_link PUBLIC mas_protocol)

find_library(UTIL_LIB util REQUIRED)  # openpty()

find_package(Threads REQUIRED)
add_executable(agent_link_tests
  tests/test_step_counter.cpp
  tests/test_serial_port.cpp
  tests/test_stock_firmware.cpp)
target_link_libraries(agent_link_tests PRIVATE agent_link ${UTIL_LIB} Threads::Threads GTest::gtest_main)
gtest_discover_tests(agent_link_tests)

# The firmware host port, as a static library built by the firmware's own Makefile (or a
# prebuilt one given with -DMAS_FW_HOSTLIB_PREBUILT=path).
get_filename_component(MAS_FW_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../../firmware/epuck_dspic ABSOLUTE)
set(MAS_FW_HOSTLIB_PREBUILT "" CACHE FILEPATH "prebuilt libepuck_fw_host.a for the link tests")
set(_fw_header ${MAS_FW_DIR}/hal/host/epuck_host.h)
set(_fw_lib "")
if(MAS_FW_HOSTLIB_PREBUILT AND EXISTS ${_fw_header})
  set(_fw_lib ${MAS_FW_HOSTLIB_PREBUILT})
elseif(EXISTS ${MAS_FW_DIR}/Makefile AND EXISTS ${_fw_header})
  set(_fw_lib ${MAS_FW_DIR}/build/host/libepuck_fw_host.a)
  add_custom_target(epuck_fw_hostlib
    COMMAND make -s -C ${MAS_FW_DIR} hostlib
    BYPRODUCTS ${_fw_lib}
    COMMENT "firmware host port (make -C firmware/epuck_dspic hostlib)")
endif()
if(_fw_lib)
  add_library(epuck_fw_host STATIC IMPORTED GLOBAL)
  set_target_properties(epuck_fw_host PROPERTIES
    IMPORTED_LOCATION ${_fw_lib}
    INTERFACE_INCLUDE_DIRECTORIES ${MAS_FW_DIR}/hal/host)
  if(TARGET epuck_fw_hostlib)
    add_dependencies(epuck_fw_host epuck_fw_hostlib)
  endif()

  file(GLOB AGENT_LINK_HIL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_hil_*.cpp)
  add_executable(agent_link_hil_tests ${AGENT_LINK_HIL_TESTS} tests/pty_robot.cpp)
  target_include_directories(agent_link_hil_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  target_link_libraries(agent_link_hil_tests PRIVATE agent_link epuck_fw_host ${UTIL_LIB}
    Threads::Threads GTest::gtest_main)
  gtest_discover_tests(agent_link_hil_tests DISCOVERY_TIMEOUT 30)

  # Figures, not a test: poll gaps while images stream, image rate, resync cost.
  add_executable(agent_link_bench bench/bench_link.cpp tests/pty_robot.cpp)
  target_include_directories(agent_link_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  target_link_libraries(agent_link_bench PRIVATE agent_link epuck_fw_host Threads::Threads ${UTIL_LIB})
else()
  message(STATUS "agent_link: firmware host port not found in firmware/epuck_dspic "
                 "(Makefile, hal/host/epuck_host.h): the link tests against the firmware core are skipped")
endif()
