# A front end's own project, built against an installed Canopy:
#   cmake --install build/release --prefix PREFIX
#   cmake -S examples/stereo_inertial_app -B build/app -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build build/app && build/app/stereo_inertial_app ../shared/data/kimera_micro_euroc
cmake_minimum_required(VERSION 3.21)
project(stereo_inertial_app LANGUAGES CXX)
find_package(canopy 0.1 REQUIRED)
add_executable(stereo_inertial_app main.cc)
# canopy::frontend (OpenCV) brings canopy::datasets (the EuRoC readers); canopy::vio is the
# back end and its pipeline.
target_link_libraries(stereo_inertial_app PRIVATE canopy::vio canopy::frontend)
