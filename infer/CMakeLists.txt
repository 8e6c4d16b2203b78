# Inference pipeline: inputs (image, folder, video, KITTI), networks, output writers.
file(GLOB EPC_INFER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(EPC_INFER_SOURCES)
  add_library(epc_infer STATIC ${EPC_INFER_SOURCES})
  target_include_directories(epc_infer PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(epc_infer PUBLIC epc_nets epc_hmp epc_data epc_data_video Eigen3::Eigen nlohmann_json::nlohmann_json)
  target_compile_options(epc_infer PRIVATE ${EPC_WARNINGS})
endif()
