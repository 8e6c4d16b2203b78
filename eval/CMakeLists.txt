# Evaluation metrics and protocols (depth, scene flow, segmentation, pose): CPU only.
file(GLOB EPC_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(EPC_EVAL_SOURCES)
  add_library(epc_eval STATIC ${EPC_EVAL_SOURCES})
  target_include_directories(epc_eval PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(epc_eval PUBLIC epc_data Eigen3::Eigen nlohmann_json::nlohmann_json)
  target_compile_options(epc_eval PRIVATE ${EPC_WARNINGS})
endif()
