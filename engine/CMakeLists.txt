# The engine core plus every op in ops/ (one file per op family, globbed so that adding an
# op is adding its files).
file(GLOB EPC_OP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ops/*.cpp)
add_library(epc_engine STATIC
  error.cpp
  context.cpp
  memory.cpp
  memory_plan.cpp
  shape.cpp
  tensor.cpp
  kernel.cpp
  kernel_variant.cpp
  recorder.cpp
  graph.cpp
  parameters.cpp
  optim.cpp
  checkpoint.cpp
  atomic_file.cpp
  fault_injection.cpp
  safetensors_read.cpp
  settings.cpp
  ${EPC_OP_SOURCES}
)
target_include_directories(epc_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(epc_engine PUBLIC Vulkan::Vulkan Threads::Threads nlohmann_json::nlohmann_json PRIVATE epc_shaders)
target_compile_options(epc_engine PRIVATE ${EPC_WARNINGS})
