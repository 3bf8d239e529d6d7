# calica_interop: calica sequences in other tools' formats. The KITTI raw /
# odometry folder layouts (kitti_layout.cc, calica_core only) and ROS 1 bags
# (rosbag_io.cc) through Debian's librosbag-dev, sensor_msgs and tf2_msgs.
# Debian's rosbag_storage.pc requires pluginlib.pc, which Debian does not ship,
# so the libraries and the include folders of its header-only dependencies
# (pluginlib -> class_loader -> rcpputils, rcutils, ament_index_cpp) are found
# one by one here.
find_library(CALICA_ROSBAG_STORAGE rosbag_storage REQUIRED)
find_library(CALICA_ROSLZ4 roslz4 REQUIRED)
find_library(CALICA_ROSTIME rostime REQUIRED)
find_library(CALICA_ROSCPP_SERIALIZATION roscpp_serialization REQUIRED)
find_library(CALICA_CPP_COMMON cpp_common REQUIRED)
find_library(CALICA_CONSOLE_BRIDGE console_bridge REQUIRED)
find_package(Boost REQUIRED COMPONENTS filesystem)
find_package(BZip2 REQUIRED)  # bag_bounds.cc decompresses bz2 chunks itself
find_path(CALICA_ROSBAG_INCLUDE rosbag/bag.h REQUIRED)
find_path(CALICA_SENSOR_MSGS_INCLUDE sensor_msgs/PointCloud2.h REQUIRED)
set(CALICA_ROS_DEP_INCLUDES)
foreach(dep pluginlib class_loader rcpputils rcutils ament_index_cpp)
  find_path(CALICA_${dep}_INCLUDE NAMES ${dep} PATHS /usr/include/${dep} NO_DEFAULT_PATH REQUIRED)
  list(APPEND CALICA_ROS_DEP_INCLUDES ${CALICA_${dep}_INCLUDE})
endforeach()

# The ROS 1 libraries and headers as one target (the bag tests write bags too).
add_library(calica_ros INTERFACE)
target_link_libraries(calica_ros INTERFACE ${CALICA_ROSBAG_STORAGE} ${CALICA_ROSLZ4} ${CALICA_ROSTIME}
  ${CALICA_ROSCPP_SERIALIZATION} ${CALICA_CPP_COMMON} ${CALICA_CONSOLE_BRIDGE} Boost::filesystem)
# ROS headers are third-party: their warnings are not ours.
target_include_directories(calica_ros SYSTEM INTERFACE ${CALICA_ROSBAG_INCLUDE} ${CALICA_ROS_DEP_INCLUDES})

add_library(calica_interop kitti_layout.cc rosbag_io.cc bag_bounds.cc)
target_link_libraries(calica_interop PUBLIC calica_core PRIVATE opencv_imgproc nlohmann_json::nlohmann_json calica_ros BZip2::BZip2)
