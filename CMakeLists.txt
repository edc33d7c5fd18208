# AUV GSTA+TDE trajectory-tracking controller and its host plant simulator.
# Layout (docs/architecture.md): control/ (pure laws, Eigen only) and protocol/ (the wire protocol,
# pure) <- hal/ (the OS: CAN, clock, files) <- config/ (TOML schema) <- vehicle/ (the vehicle
# description) <- firmware/, sim_host/ (the applications), tools/ (operator and log tools)
# <- sitl/ (firmware and simulator in one process).
cmake_minimum_required(VERSION 3.25)
project(auv_gsta_tde VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Host-only parts (simulator, SITL, plots, results) are off in cross builds by default; the control,
# hal, vehicle and firmware libraries and their unit tests build everywhere.
if(CMAKE_CROSSCOMPILING)
  set(_auv_host_default OFF)
else()
  set(_auv_host_default ON)
endif()
option(AUV_BUILD_TESTS "Build the GoogleTest suites" ON)
option(AUV_BUILD_SIM "Build the host plant simulator (sim_host/) and the SITL target (sitl/)" ${_auv_host_default})
option(AUV_BUILD_BENCH "Build the Google Benchmark targets" ${_auv_host_default})
option(AUV_VCAN_TESTS "Register the vcan test label (runs in a QEMU guest where the host has no CAN)" ${_auv_host_default})
option(AUV_BUILD_PIL "Cross builds: also build auv-sim for the target (linked statically, like auv-fw) and register the processor-in-the-loop tests (tests/pil/, label pil; docs/deploy.md)" OFF)
option(AUV_FUZZ "Build the libFuzzer harnesses in tests/fuzz/ (clang only; preset fuzz)" OFF)
if(AUV_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "AUV_FUZZ=ON needs clang (libFuzzer); this is ${CMAKE_CXX_COMPILER_ID}. "
                      "Use the fuzz preset (clang++-22, toolchain/setup-host.sh installs it).")
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/toolchain/cmake)
include(AuvCommon)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(control)
add_subdirectory(protocol)
add_subdirectory(hal)
add_subdirectory(config)
add_subdirectory(vehicle)
add_subdirectory(firmware)
add_subdirectory(tools)
if(AUV_BUILD_SIM)
  add_subdirectory(sim_host)
  add_subdirectory(sitl)
endif()
# The arrows point one way (docs/architecture.md): protocol/ and control/ depend on nothing
# first-party; hal/ (the OS layer) only on protocol/; config/ on hal/; the vehicle description
# reaches neither application; the operator tools reach neither application; no simulator library
# reaches the firmware; only sitl/ links both.
set(_auv_apps auv_firmware auv_sim auv_sim_cli auv_sim_can auv_sitl auv_topside)
auv_forbid_link(auv_protocol auv_control auv_hal auv_config auv_vehicle ${_auv_apps})
auv_forbid_link(auv_control auv_protocol auv_hal auv_config auv_vehicle ${_auv_apps})
auv_forbid_link(auv_hal auv_control auv_config auv_vehicle ${_auv_apps})
auv_forbid_link(auv_config auv_control auv_vehicle ${_auv_apps})
auv_forbid_link(auv_vehicle ${_auv_apps})
auv_forbid_link(auv_topside auv_control auv_config auv_vehicle auv_firmware auv_sim auv_sim_cli
                auv_sim_can auv_sitl)
auv_forbid_link(auv_firmware auv_sim auv_sim_cli auv_sim_can auv_sitl auv_topside)
foreach(_auv_sim_target auv_sim auv_sim_cli auv_sim_can)
  auv_forbid_link(${_auv_sim_target} auv_firmware auv_sitl auv_topside)
endforeach()
if(AUV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# Processor in the loop (docs/deploy.md, "Processor in the loop"): the target's auv-sim runs beside
# auv-fw in an emulated guest of the target's architecture. It is added after tests/ on purpose,
# so that none of the host suites that check TARGET auv-sim register in a cross build.
if(AUV_BUILD_PIL AND NOT AUV_BUILD_SIM)
  add_subdirectory(sim_host)
  add_subdirectory(sitl)
endif()
if(AUV_BUILD_PIL AND AUV_BUILD_TESTS)
  add_subdirectory(tests/pil)
endif()
if(AUV_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
