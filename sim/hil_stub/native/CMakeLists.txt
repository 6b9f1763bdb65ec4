# hil_world: the HIL stub's native world (physics, collisions, IR, camera, link pacing and the
# firmware step loop), a pybind11 module shared by the HIL stub and the batch simulator.
# Built into ${MAS_PYTHON_OUT} beside agent_core. pybind11 is required (scripts/setup
# installs it into the venv); without it the build fails, naming it.
mas_require_pybind11("the HIL's native world (hil_world)")
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(hil_world
  src/module.cpp
  src/world.cpp
  src/scene.cpp
  src/ir.cpp
  src/camera.cpp
  src/collide.cpp
  src/link.cpp
  src/firmware_api.cpp)
target_include_directories(hil_world PRIVATE ${CMAKE_SOURCE_DIR}/firmware/epuck_dspic/hal/host)
target_link_libraries(hil_world PRIVATE ${CMAKE_DL_LIBS})
if(NOT MAS_PYTHON_OUT)
  set(MAS_PYTHON_OUT ${CMAKE_BINARY_DIR}/python)
endif()
set_target_properties(hil_world PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MAS_PYTHON_OUT})
