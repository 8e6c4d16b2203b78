find_package(benchmark REQUIRED)
# epc-bench: every apps/bench/*.cpp registers its own Google Benchmark cases.
file(GLOB EPC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
add_executable(epc-bench ${EPC_BENCH_SOURCES})
target_include_directories(epc-bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(epc-bench PRIVATE epc_engine epc_hmp epc_nets benchmark::benchmark nlohmann_json::nlohmann_json)
target_compile_options(epc-bench PRIVATE ${EPC_WARNINGS})
if(TARGET epc_train)  # the train_step benchmarks
  target_link_libraries(epc-bench PRIVATE epc_train)
endif()
if(TARGET epc_infer)  # the inference graphs
  target_link_libraries(epc-bench PRIVATE epc_infer)
endif()

# epc-synth: KITTI-like synthetic sequences with exact ground truth.
find_package(CLI11 CONFIG REQUIRED)
add_executable(epc-synth ${CMAKE_CURRENT_SOURCE_DIR}/synth/main.cpp)
target_link_libraries(epc-synth PRIVATE epc_data CLI11::CLI11)
target_compile_options(epc-synth PRIVATE ${EPC_WARNINGS})

# epc-train, epc-infer, epc-eval: thin command lines over the train/, infer/ and eval/ libraries.
foreach(app train infer eval)
  file(GLOB EPC_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${app}/*.cpp)
  if(EPC_APP_SOURCES AND TARGET epc_${app})
    add_executable(epc-${app} ${EPC_APP_SOURCES})
    target_include_directories(epc-${app} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(epc-${app} PRIVATE epc_${app} CLI11::CLI11)
    target_compile_options(epc-${app} PRIVATE ${EPC_WARNINGS})
  endif()
endforeach()

# epc-allreduce-bench: the gradient sum of data-parallel training, under mpirun (MPI builds only).
if(TARGET epc_train AND MPI_CXX_FOUND)
  add_executable(epc-allreduce-bench ${CMAKE_CURRENT_SOURCE_DIR}/allreduce_bench/main.cpp)
  target_include_directories(epc-allreduce-bench PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(epc-allreduce-bench PRIVATE epc_train CLI11::CLI11)
  target_compile_options(epc-allreduce-bench PRIVATE ${EPC_WARNINGS})
endif()
