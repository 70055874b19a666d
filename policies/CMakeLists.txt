# parz::policies — the built-in scheduling policies, one file each, registered by name.
# Depends only on parz::scheduling.
parz_add_module(policies
  SOURCES src/builtin.cpp src/static.cpp src/fifo.cpp src/priority_points.cpp
          src/work_stealing.cpp src/job_sharing.cpp src/timestamp_resplit.cpp src/previous_frame.cpp
  PUBLIC parz::scheduling
  EXPORT ${PARZ_EXPORT_SCHEDULING})
