# render: transfer functions, the camera, the renderer table and the CPU ray
# caster, pre-integration, the float64 reference.  Reads voxels only
# through struct trex_brick_data; opens no files.
trex_add_library(trex_render
  SOURCES tf.c camera.c clip.c mesh.c footprint.c cells.c raycast.c march_scalar.c reference.c preint.c
    renderer.c raycaster.c
  HEADERS trex_render.h trex_renderer.h)
target_link_libraries(trex_render PUBLIC trex_common m PRIVATE PkgConfig::CJSON)
# The texture slicer: GL through a context back end opened at run time
# (gl_osmesa.c: dlopen of libOSMesa; gl_egl.c: dlopen of libEGL, a GPU
# without a display), so only GL's and EGL's headers are needed to build
# it; without GL's header it is left out of the table, without EGL's the
# EGL back end is.
include(CheckIncludeFile)
check_include_file(GL/glcorearb.h TREX_HAVE_GLCOREARB)
check_include_file(EGL/egl.h TREX_HAVE_EGL_H)
if(TREX_HAVE_GLCOREARB)
  target_sources(trex_render PRIVATE slicer.c gl.c gl_osmesa.c)
  target_compile_definitions(trex_render PRIVATE TREX_HAVE_SLICER=1)
  target_link_libraries(trex_render PRIVATE ${CMAKE_DL_LIBS} Threads::Threads)
  if(TREX_HAVE_EGL_H)
    target_sources(trex_render PRIVATE gl_egl.c)
    target_compile_definitions(trex_render PRIVATE TREX_HAVE_EGL=1)
  else()
    message(STATUS "EGL/egl.h not found: the slicer draws with OSMesa only")
  endif()
else()
  message(STATUS "GL/glcorearb.h not found: building without the slicer")
endif()
# The ray caster's hot loops; the SIMD ones in files of their own, built
# for their instruction set and called only where the CPU has it.
set_source_files_properties(raycast.c march_scalar.c cells.c
  PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_sources(trex_render PRIVATE march_avx2.c march_avx512.c)
  set_source_files_properties(march_avx2.c PROPERTIES COMPILE_OPTIONS
    "-O3;-fno-trapping-math;-mavx2")
  set_source_files_properties(march_avx512.c PROPERTIES COMPILE_OPTIONS
    "-O3;-fno-trapping-math;-mavx512f")
endif()
