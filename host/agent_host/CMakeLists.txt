# The per-robot controller: bus binding (Rust zenoh shim + C++ RAII wrapper), controller
# library, e-puck link, the executable, Python bindings and benchmarks. Each part has its own
# folder and CMakeLists.
foreach(part bus control link app python bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
