# mas_require_pybind11(WHAT): finds pybind11 in the venv's Python (Python_EXECUTABLE) for the
# module named WHAT, or stops the configure naming it: the project's Python modules are not
# optional (the batch simulator, the HIL and the tests need them).
function(mas_require_pybind11 what)
  if(NOT Python_EXECUTABLE)
    find_package(Python COMPONENTS Interpreter REQUIRED)
  endif()
  execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
                  OUTPUT_VARIABLE dir OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pybind11 not found for ${Python_EXECUTABLE} (${Python_EXECUTABLE} -m pybind11 "
                        "--cmakedir failed): ${what} cannot be built. Install the venv's requirements "
                        "(scripts/setup) or pass -DPython_EXECUTABLE=<venv python>.")
  endif()
  set(pybind11_DIR ${dir} PARENT_SCOPE)
endfunction()
