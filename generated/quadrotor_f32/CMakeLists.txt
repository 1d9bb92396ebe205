# Static library nnbs_quadrotor_f32 from the generated sources (nnbs codegen, CasADi 3.8.2).
# Use: add_subdirectory(<this folder>) and target_link_libraries(app PRIVATE nnbs_quadrotor_f32).
cmake_minimum_required(VERSION 3.13)
project(nnbs_quadrotor_f32 C)
add_library(nnbs_quadrotor_f32 STATIC nnbs_quadrotor_f32.c nnbs_quadrotor_f32_eval.c)
target_include_directories(nnbs_quadrotor_f32 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(nnbs_quadrotor_f32 PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
find_library(NNBS_LIBM m)
if(NNBS_LIBM)
  target_link_libraries(nnbs_quadrotor_f32 PUBLIC ${NNBS_LIBM})
endif()
