cmake_minimum_required(VERSION 3.22)
project(epc_vk LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Vulkan REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)  # Debian 12: the target is yaml-cpp
find_package(Eigen3 3.4 REQUIRED NO_MODULE)  # host linear algebra (Debian: libeigen3-dev)
find_package(CLI11 CONFIG QUIET)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
# Data-parallel training over MPI (Debian: libopenmpi-dev, openmpi-bin). Without it the build
# has the single-process communicator only, and the tests that need mpirun are not registered.
option(EPC_WITH_MPI "Build the MPI communicator when MPI is found" ON)
if(EPC_WITH_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)  # the C API only; no deprecated C++ bindings
  find_package(MPI COMPONENTS CXX)
endif()

# Warnings apply to the project's own targets only.
# `VkFooInfo info{VK_STRUCTURE_TYPE_FOO}` (the idiomatic Vulkan C initialiser) zero-fills the
# rest by the language rules; -Wmissing-field-initializers would flag every one of them.
set(EPC_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wno-missing-field-initializers)

# AddressSanitizer + UndefinedBehaviorSanitizer on every target of the tree (scripts/test.sh
# builds it into build-asan/; docs/reliability.md, "Sanitizers and CI"). A UBSan finding
# aborts the process (no recovery), so it fails its test like an ASan one.
option(EPC_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(EPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# The fuzz build (fuzz/, scripts/fuzz.sh): libFuzzer targets over the file readers, built with
# clang under ASan + UBSan in a build folder of its own. It builds only the host-side sources
# the readers need, none of the device code, and nothing else of the project.
option(EPC_FUZZ "Build the libFuzzer targets of fuzz/ (clang) instead of the project" OFF)
if(EPC_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

include(cmake/EmbedShaders.cmake)
epc_embed_shaders(epc_shaders ${CMAKE_CURRENT_SOURCE_DIR}/shaders)

add_subdirectory(engine)
add_subdirectory(hmp)
add_subdirectory(nets)
add_subdirectory(data)
add_subdirectory(eval)
add_subdirectory(infer)
add_subdirectory(dist)
add_subdirectory(train)
add_subdirectory(apps)

option(EPC_BUILD_TESTS "Build the GoogleTest suites" ON)
if(EPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
