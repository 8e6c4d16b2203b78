# epc::data: KITTI codecs and calibration, LiDAR projection, datasets, batching and
# augmentation, and the synthetic scene generator (data/synth*). One library from every
# data/*.cpp (globbed, so adding a source is adding its file).
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

file(GLOB EPC_DATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(epc_data STATIC ${EPC_DATA_SOURCES})
target_include_directories(epc_data PUBLIC ${PROJECT_SOURCE_DIR})
# epc_engine for epc::Error (engine/error.hpp); Eigen for the geometry in the headers.
target_link_libraries(epc_data PUBLIC epc_engine Eigen3::Eigen Threads::Threads
                      PRIVATE PNG::PNG JPEG::JPEG nlohmann_json::nlohmann_json)
target_compile_options(epc_data PRIVATE ${EPC_WARNINGS})

# epc_data_video: VideoDataset and write_video (data/video/*.cpp) through OpenCV's videoio
# (Debian: libopencv-videoio-dev). Kept out of epc_data because videoio loads ~240 shared
# libraries (FFmpeg, GStreamer): about 0.25 s of CPU at the start of every process linking
# it, which every test process would pay. Debian's per-module -dev packages ship no
# OpenCVConfig.cmake (only the large libopencv-dev does), so the libraries are found one by
# one. Without them the target still builds and VideoDataset throws an Error saying so.
file(GLOB EPC_DATA_VIDEO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/video/*.cpp)
add_library(epc_data_video STATIC ${EPC_DATA_VIDEO_SOURCES})
target_link_libraries(epc_data_video PUBLIC epc_data)
target_compile_options(epc_data_video PRIVATE ${EPC_WARNINGS})
find_path(EPC_OPENCV_INCLUDE_DIR opencv2/videoio.hpp PATH_SUFFIXES opencv4)
find_library(EPC_OPENCV_CORE_LIB opencv_core)
find_library(EPC_OPENCV_IMGPROC_LIB opencv_imgproc)
find_library(EPC_OPENCV_VIDEOIO_LIB opencv_videoio)
if(EPC_OPENCV_INCLUDE_DIR AND EPC_OPENCV_CORE_LIB AND EPC_OPENCV_IMGPROC_LIB AND EPC_OPENCV_VIDEOIO_LIB)
  target_include_directories(epc_data_video SYSTEM PRIVATE ${EPC_OPENCV_INCLUDE_DIR})
  target_link_libraries(epc_data_video PRIVATE ${EPC_OPENCV_VIDEOIO_LIB} ${EPC_OPENCV_IMGPROC_LIB}
                        ${EPC_OPENCV_CORE_LIB})
  target_compile_definitions(epc_data_video PRIVATE EPC_HAVE_OPENCV=1)
  message(STATUS "epc_data_video: OpenCV videoio found")
else()
  message(STATUS "epc_data_video: OpenCV videoio not found: video files disabled (apt-get install libopencv-videoio-dev)")
endif()
