# parz::analysis — metrics, reports and simulation built from run traces. Depends on
# parz::scheduling (and on parz::sweep only for image error).
parz_add_module(analysis
  SOURCES src/metrics.cpp src/report.cpp
  PUBLIC parz::scheduling nlohmann_json::nlohmann_json
  EXPORT ${PARZ_EXPORT_SWEEP})
