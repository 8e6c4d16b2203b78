# libFuzzer targets, one per file reader (docs/reliability.md, "Fuzzing"), under ASan + UBSan.
# Configured by the top level with -DEPC_FUZZ=ON and clang; scripts/fuzz.sh does it:
#   cmake -S . -B build-fuzz -DEPC_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++
# The readers are compiled here from their own sources (host code only): the engine's device
# code, the shaders and the networks are not built.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "EPC_FUZZ needs clang for libFuzzer: -DCMAKE_CXX_COMPILER=clang++")
endif()
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)

# fuzzer-no-link: coverage instrumentation for the libraries; only the targets link libFuzzer's
# main. A UBSan finding aborts (no recovery), so the fuzzer keeps it as a crash.
set(EPC_FUZZ_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
add_compile_options(${EPC_FUZZ_SANITIZE} -fsanitize=fuzzer-no-link -g)
add_link_options(${EPC_FUZZ_SANITIZE})

set(R ${PROJECT_SOURCE_DIR})
# epc::Error and printable, settings, Shape, read_safetensors.
add_library(epc_fuzz_host STATIC ${R}/engine/error.cpp ${R}/engine/settings.cpp ${R}/engine/shape.cpp
                                 ${R}/engine/safetensors_read.cpp)
target_include_directories(epc_fuzz_host PUBLIC ${R})
target_link_libraries(epc_fuzz_host PUBLIC Vulkan::Headers nlohmann_json::nlohmann_json)

file(GLOB EPC_FUZZ_DATA_SOURCES CONFIGURE_DEPENDS ${R}/data/*.cpp)
add_library(epc_fuzz_data STATIC ${EPC_FUZZ_DATA_SOURCES})
target_link_libraries(epc_fuzz_data PUBLIC epc_fuzz_host Eigen3::Eigen Threads::Threads PRIVATE PNG::PNG JPEG::JPEG)

file(GLOB EPC_FUZZ_EVAL_SOURCES CONFIGURE_DEPENDS ${R}/eval/*.cpp)
add_library(epc_fuzz_eval STATIC ${EPC_FUZZ_EVAL_SOURCES})
target_link_libraries(epc_fuzz_eval PUBLIC epc_fuzz_data)

add_library(epc_fuzz_config STATIC ${R}/train/yaml_config.cpp ${R}/train/config.cpp ${R}/nets/model_config.cpp)
target_link_libraries(epc_fuzz_config PUBLIC epc_fuzz_host PRIVATE yaml-cpp)

# One target per reader: fuzz_<name> from <name>.cpp, linked with the library it reads through.
function(epc_fuzz_target name lib)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${lib})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_options(fuzz_${name} PRIVATE ${EPC_WARNINGS})
endfunction()
epc_fuzz_target(kitti_scalar_png epc_fuzz_data)   # disparity and depth maps
epc_fuzz_target(kitti_flow_png epc_fuzz_data)
epc_fuzz_target(obj_map_png epc_fuzz_data)
epc_fuzz_target(png_image epc_fuzz_data)
epc_fuzz_target(jpeg_image epc_fuzz_data)
epc_fuzz_target(calib_cam_to_cam epc_fuzz_data)
epc_fuzz_target(calib_velo_to_cam epc_fuzz_data)
epc_fuzz_target(calib_object epc_fuzz_data)
epc_fuzz_target(split_file epc_fuzz_data)
epc_fuzz_target(velodyne_bin epc_fuzz_data)
epc_fuzz_target(yaml_config epc_fuzz_config)
epc_fuzz_target(safetensors epc_fuzz_host)
epc_fuzz_target(model_json epc_fuzz_config)
epc_fuzz_target(eval_pose epc_fuzz_eval)

# Writes the seeds no other source has (checkpoints, configs, JPEGs, small PNGs); the script
# adds epc-synth's files and the samples of shared/data.
add_executable(fuzz_seeds ${CMAKE_CURRENT_SOURCE_DIR}/seeds.cpp)
target_link_libraries(fuzz_seeds PRIVATE epc_fuzz_eval epc_fuzz_config)
target_compile_options(fuzz_seeds PRIVATE ${EPC_WARNINGS})
