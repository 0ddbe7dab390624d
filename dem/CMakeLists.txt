# pulvis::dem. Public headers sit beside the sources and are included as "dem/NAME.hpp".
file(GLOB dem_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(pulvis_dem STATIC ${dem_sources})
add_library(pulvis::dem ALIAS pulvis_dem)
target_include_directories(pulvis_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pulvis_dem PUBLIC pulvis::common Eigen3::Eigen OpenMP::OpenMP_CXX GSL::gsl)
