# agent_core: Python bindings (pybind11 from the venv) of the controller library, so the batch
# simulator runs the same planner and controller code. Built into ${MAS_PYTHON_OUT}.
if(NOT Python_EXECUTABLE)
  find_package(Python COMPONENTS Interpreter REQUIRED)
endif()
execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
                OUTPUT_VARIABLE AGENT_CORE_PYBIND11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE AGENT_CORE_PYBIND11_RC)
if(NOT AGENT_CORE_PYBIND11_RC EQUAL 0)
  # The batch simulator and the binding tests need agent_core: no build without it.
  message(FATAL_ERROR "pybind11 not found for ${Python_EXECUTABLE} (${Python_EXECUTABLE} -m pybind11 "
                      "--cmakedir failed): the agent_core Python bindings cannot be built. Install "
                      "the venv's requirements (scripts/setup) or pass -DPython_EXECUTABLE=<venv python>.")
endif()
set(pybind11_DIR ${AGENT_CORE_PYBIND11_DIR})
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
