# pipeline: the frame path -- read, render (through the renderer table),
# composite, sink -- for one frame or a playback, its report and trace;
# frame lists; the float64 reference of a step.
trex_add_library(trex_pipeline
  SOURCES pipeline.c plan.c stages.c report.c trace.c still.c reference.c frames.c view.c
    adaptive.c decomp.c
  HEADERS trex_pipeline.h)
target_link_libraries(trex_pipeline PUBLIC trex_io trex_render trex_composite
  PRIVATE Threads::Threads m)
