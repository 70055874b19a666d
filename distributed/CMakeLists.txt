# parz::distributed — rank-level strategies for rendering one frame on several MPI ranks: plans
# of which rank renders which tile. No MPI here (the MPI engine is in apps/mpi_render.cpp), so
# the simulator and other renderers can use the plans alone. Depends only on parz::scheduling.
parz_add_module(distributed
  SOURCES src/strategy.cpp
  PUBLIC parz::scheduling
  EXPORT ${PARZ_EXPORT_SCHEDULING})
