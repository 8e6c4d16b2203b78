# DepthNet, MotionNet, FlowNet: built only from engine ops; pair_forward joins them with the HMP.
file(GLOB EPC_NET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(epc_nets STATIC ${EPC_NET_SOURCES})
target_link_libraries(epc_nets PUBLIC epc_engine epc_hmp nlohmann_json::nlohmann_json)
target_compile_options(epc_nets PRIVATE ${EPC_WARNINGS})
