# Benchmarks of the controller library (print figures; not registered as tests).
add_executable(agent_control_bench bench_control.cpp)
target_link_libraries(agent_control_bench PRIVATE agent_control)
