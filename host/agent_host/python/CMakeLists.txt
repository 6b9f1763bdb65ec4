# agent_core: Python bindings (pybind11 from the venv) of the controller library, so the batch
# simulator runs the same planner and controller code. Built into ${MAS_PYTHON_OUT}.
mas_require_pybind11("the agent_core Python bindings")
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(agent_core
  src/module.cpp
  src/bind_params.cpp
  src/bind_planner.cpp
  src/bind_controller.cpp
  src/bind_detector.cpp)
target_link_libraries(agent_core PRIVATE agent_control)
if(NOT MAS_PYTHON_OUT)
  set(MAS_PYTHON_OUT ${CMAKE_BINARY_DIR}/python)
endif()
set_target_properties(agent_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MAS_PYTHON_OUT})
