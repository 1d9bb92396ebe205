# Static library nnbs_quadrotor from the generated sources (nnbs codegen, CasADi 3.8.2).
# Use: add_subdirectory(<this folder>) and target_link_libraries(app PRIVATE nnbs_quadrotor).
cmake_minimum_required(VERSION 3.13)
project(nnbs_quadrotor C)
add_library(nnbs_quadrotor STATIC nnbs_quadrotor.c nnbs_quadrotor_eval.c)
target_include_directories(nnbs_quadrotor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(nnbs_quadrotor PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
find_library(NNBS_LIBM m)
if(NNBS_LIBM)
  target_link_libraries(nnbs_quadrotor PUBLIC ${NNBS_LIBM})
endif()
