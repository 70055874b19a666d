# parz::scheduling — the generic tile-scheduling framework. Knows nothing about volumes;
# depends only on parz::base and oneTBB, so another tile renderer can use it through the installed package.
parz_add_module(scheduling
  SOURCES src/rect.cpp src/registry.cpp src/frame_log.cpp src/executor.cpp src/threads.cpp
  PUBLIC parz::base TBB::tbb
  EXPORT ${PARZ_EXPORT_SCHEDULING})
