# The bus binding: the Rust zenoh shim (built by cargo into a static library, in a target
# directory outside the clone so CI reuses it) and the RAII C++ wrapper `agent_bus`.

find_program(CARGO_EXECUTABLE cargo HINTS $ENV{HOME}/.cargo/bin REQUIRED)

# scripts/env.sh exports CARGO_TARGET_DIR; the fallback matches its default.
if(DEFINED ENV{CARGO_TARGET_DIR} AND NOT "$ENV{CARGO_TARGET_DIR}" STREQUAL "")
  set(_cargo_target_default "$ENV{CARGO_TARGET_DIR}")
else()
  set(_cargo_target_default "$ENV{HOME}/.cache/epuck-mas/cargo-target")
endif()
set(MAS_CARGO_TARGET_DIR "${_cargo_target_default}" CACHE PATH "cargo target directory for the zenoh shim")

set(ZSHIM_DIR ${CMAKE_CURRENT_SOURCE_DIR}/zenoh_shim)
set(ZSHIM_LIB ${MAS_CARGO_TARGET_DIR}/release/libzenoh_shim.a)

# Cargo runs on every build and its own fingerprints decide what to rebuild (a no-op takes
# under a second), so edits to the crate, a changed lock file or a deleted target directory are
# always picked up; consumers relink only when the library actually changed (BYPRODUCTS).
add_custom_target(zenoh_shim_cargo ALL
  COMMAND ${CMAKE_COMMAND} -E env CARGO_TARGET_DIR=${MAS_CARGO_TARGET_DIR}
          ${CARGO_EXECUTABLE} build --release --locked --manifest-path ${ZSHIM_DIR}/Cargo.toml
  BYPRODUCTS ${ZSHIM_LIB}
  COMMENT "cargo build of the zenoh shim (first build of zenoh takes ~4 min)"
  USES_TERMINAL
  VERBATIM)

find_package(Threads REQUIRED)
add_library(zenoh_shim STATIC IMPORTED GLOBAL)
set_target_properties(zenoh_shim PROPERTIES
  IMPORTED_LOCATION ${ZSHIM_LIB}
  INTERFACE_INCLUDE_DIRECTORIES ${CMAKE_CURRENT_SOURCE_DIR}/include
  INTERFACE_LINK_LIBRARIES "Threads::Threads;${CMAKE_DL_LIBS};m;rt;util")
add_dependencies(zenoh_shim zenoh_shim_cargo)

add_library(agent_bus STATIC
  src/error.cpp
  src/publisher.cpp
  src/queryable.cpp
  src/session.cpp)
target_include_directories(agent_bus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(agent_bus PUBLIC zenoh_shim)
add_dependencies(agent_bus zenoh_shim_cargo)

# Unit tests of the wrapper over real loopback sessions.
file(GLOB AGENT_BUS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
if(AGENT_BUS_TESTS)
  add_executable(agent_bus_tests ${AGENT_BUS_TESTS})
  target_link_libraries(agent_bus_tests PRIVATE agent_bus GTest::gtest_main)
  gtest_discover_tests(agent_bus_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS bus)
endif()

# The C++ side of tests/interop (driven by pytest against Python eclipse-zenoh); it speaks
# real bus payloads through the C++ codec.
if(TARGET mas_protocol)
  add_executable(zenoh_interop_peer tools/zenoh_interop_peer.cpp)
  target_link_libraries(zenoh_interop_peer PRIVATE agent_bus mas_protocol)
endif()

# The shim's own Rust unit tests (message cleaning, panic guard, callback gate).
add_test(NAME zenoh_shim.cargo_test
  COMMAND ${CMAKE_COMMAND} -E env CARGO_TARGET_DIR=${MAS_CARGO_TARGET_DIR}
          ${CARGO_EXECUTABLE} test --release --locked --quiet --manifest-path ${ZSHIM_DIR}/Cargo.toml)
set_tests_properties(zenoh_shim.cargo_test PROPERTIES LABELS bus TIMEOUT 900)

# Figures of the binding over loopback (prints; not registered as a test).
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(agent_bus_bench bench/bench_bus.cpp)
  target_link_libraries(agent_bus_bench PRIVATE agent_bus benchmark::benchmark)
endif()
