# C++ codecs of both wire formats (bus payloads, e-puck serial client side), shared by every
# C++ component. Each codec adds its own sources below.
file(GLOB MAS_PROTOCOL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(MAS_PROTOCOL_SRC)
  add_library(mas_protocol STATIC ${MAS_PROTOCOL_SRC})
  target_include_directories(mas_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  find_package(ZLIB REQUIRED)
  target_link_libraries(mas_protocol PUBLIC ZLIB::ZLIB)
  # Default for mas::vectors::vectors_dir() (the source tree); $MAS_VECTORS_DIR overrides it.
  target_compile_definitions(mas_protocol PRIVATE MAS_VECTORS_DIR_DEFAULT="${MAS_VECTORS_DIR}")
  file(GLOB MAS_PROTOCOL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cpp)
  if(MAS_PROTOCOL_TESTS)
    add_executable(mas_protocol_tests ${MAS_PROTOCOL_TESTS})
    target_link_libraries(mas_protocol_tests PRIVATE mas_protocol GTest::gtest_main)
    target_compile_definitions(mas_protocol_tests PRIVATE MAS_VECTORS_DIR="${MAS_VECTORS_DIR}")
    gtest_discover_tests(mas_protocol_tests)
  endif()
endif()
