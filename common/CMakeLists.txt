# pulvis::common: the error type, config reading, atomic output, HDF5 wrapper, progress line.
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/common/version.hpp @ONLY)
file(GLOB common_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(pulvis_common STATIC ${common_sources})
add_library(pulvis::common ALIAS pulvis_common)
target_include_directories(pulvis_common PUBLIC ${PROJECT_SOURCE_DIR}
                                                ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(pulvis_common PUBLIC tomlplusplus::tomlplusplus hdf5::hdf5)
