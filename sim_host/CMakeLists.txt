# sim_host/: the host plant simulator. Library auv_sim (plant, disturbances, measurement model,
# scenario files, lock-step runner, metrics, output writers, the vehicle's thrusters for the
# reference feasibility), auv_sim_cli (the run and sweep subcommands) and, in can_node/, the CAN
# node. Host-only (AUV_BUILD_SIM); links the same auv_control and auv_vehicle as auv-fw and nothing
# of auv-fw's own: the auv-sim executable, whose `can` subcommand runs auv-fw's loop in the same
# process, is assembled in sitl/ (docs/architecture.md).
find_package(tomlplusplus 3 REQUIRED)
find_package(CLI11 2 REQUIRED)

add_library(auv_sim STATIC
  src/disturbance.cpp
  src/feasibility.cpp
  src/measurement.cpp
  src/output.cpp
  src/plant.cpp
  src/runner.cpp
  src/scenario.cpp
  src/sweep.cpp
  src/vehicle_thrusters.cpp)
target_include_directories(auv_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(Threads REQUIRED)
target_link_libraries(auv_sim PUBLIC auv_control auv_vehicle Eigen3::Eigen
                      PRIVATE auv_hal auv_config tomlplusplus::tomlplusplus Threads::Threads)
auv_warnings(auv_sim)

# The plots need a python3 that can import matplotlib. A pyenv or venv python3 first on PATH may
# lack it, so try the candidates in order and remember the first that works (override with
# -DAUV_SIM_PYTHON=... or the environment variable AUV_SIM_PYTHON at run time).
if(NOT AUV_SIM_PYTHON)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  set(_auv_py_found "")
  foreach(_py ${Python3_EXECUTABLE} /usr/bin/python3 python3)
    execute_process(COMMAND ${_py} -c "import matplotlib" RESULT_VARIABLE _rc
                    OUTPUT_QUIET ERROR_QUIET)
    if(_rc EQUAL 0)
      set(_auv_py_found ${_py})
      break()
    endif()
  endforeach()
  if(_auv_py_found)
    set(AUV_SIM_PYTHON ${_auv_py_found} CACHE STRING "python3 with matplotlib for auv-sim plots")
  else()
    message(WARNING "No python3 with matplotlib found: auv-sim plots will fail until "
                    "python3-matplotlib is installed (use --no-plots meanwhile)")
    set(AUV_SIM_PYTHON python3 CACHE STRING "python3 with matplotlib for auv-sim plots")
  endif()
endif()
set(AUV_SIM_PLOT_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/plots/plot_run.py)

# The run and sweep subcommands (app/*_command.hpp), for the auv-sim executable (sitl/).
add_library(auv_sim_cli STATIC app/run_command.cpp app/sweep_command.cpp)
target_include_directories(auv_sim_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/app)
target_link_libraries(auv_sim_cli PUBLIC auv_sim CLI11::CLI11 PRIVATE auv_hal)
target_compile_definitions(auv_sim_cli PRIVATE
  AUV_SIM_PYTHON="${AUV_SIM_PYTHON}"
  AUV_SIM_PLOT_SCRIPT="${AUV_SIM_PLOT_SCRIPT}")
auv_warnings(auv_sim_cli)
# GCC 12 reports -Wnull-dereference inside libstdc++'s std::string as inlined into CLI11's
# header-only parser (a false positive in third-party code); only the CLI translation units
# that include CLI11 drop that one warning.
set_source_files_properties(app/run_command.cpp app/sweep_command.cpp PROPERTIES
  COMPILE_OPTIONS -Wno-null-dereference)

# `cmake --build <dir> --target results`: runs every scenario and regenerates docs/results.md
# and docs/figures/ from the measured metrics (auv-sim is the executable sitl/ assembles).
file(GLOB _auv_scenarios CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/*.toml)
add_custom_target(results
  COMMAND ${AUV_SIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plots/make_results.py
          --auv-sim $<TARGET_FILE:auv-sim>
          --work ${CMAKE_BINARY_DIR}/results
          --doc ${CMAKE_CURRENT_SOURCE_DIR}/../docs/results.md
          --figures ${CMAKE_CURRENT_SOURCE_DIR}/../docs/figures
          ${_auv_scenarios}
  DEPENDS auv-sim
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/..
  COMMENT "Running every scenario and writing docs/results.md"
  VERBATIM)

# `cmake --build <dir> --target results-envelope`: only the envelope sweeps over CAN (docs/firmware.md, "Thruster lag model",
# sim_host/sweeps/envelope_can*.toml), their tables, maps and section of docs/results.md.
add_custom_target(results-envelope
  COMMAND ${AUV_SIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plots/make_results.py --only-envelope
          --auv-sim $<TARGET_FILE:auv-sim>
          --work ${CMAKE_BINARY_DIR}/results
          --doc ${CMAKE_CURRENT_SOURCE_DIR}/../docs/results.md
          --figures ${CMAKE_CURRENT_SOURCE_DIR}/../docs/figures
          ${_auv_scenarios}
  DEPENDS auv-sim
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/..
  COMMENT "Running the envelope sweeps over CAN and rewriting their section of docs/results.md"
  VERBATIM)

# The CAN side of the simulator (sim_host/can_node/, needs hal/ and vehicle/); sitl/ builds
# `auv-sim can` on it. AUV_SIM_CAN_NODE=OFF builds the lock-step simulator alone.
option(AUV_SIM_CAN_NODE "Build sim_host/can_node (the auv-sim can subcommand)" ON)
if(AUV_SIM_CAN_NODE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/can_node/CMakeLists.txt)
  add_subdirectory(can_node)
endif()
