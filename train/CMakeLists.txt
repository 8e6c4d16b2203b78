# The EPC training procedure: configs, stages, step graphs, checkpoints, logging.
file(GLOB EPC_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(EPC_TRAIN_SOURCES)
  add_library(epc_train STATIC ${EPC_TRAIN_SOURCES})
  target_include_directories(epc_train PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(epc_train PUBLIC epc_nets epc_hmp epc_data epc_eval epc_dist nlohmann_json::nlohmann_json PRIVATE yaml-cpp)
  target_compile_options(epc_train PRIVATE ${EPC_WARNINGS})
endif()
