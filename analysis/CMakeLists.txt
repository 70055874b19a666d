# parz::analysis — metrics, cost profiles and model, the simulator, emulation, reports and
# trace export, all built from run traces through the TileRenderer interface. Depends on
# parz::scheduling only (and nlohmann_json; parz::distributed, the rank plans, is scheduling-only
# too), so any tile renderer gets the whole module.
parz_add_module(analysis
  SOURCES src/metrics.cpp src/report.cpp src/cost_model.cpp src/profile.cpp src/simulator.cpp src/rank_sim.cpp src/html_report.cpp src/run_check.cpp src/common_bound.cpp src/sync_model.cpp
  PUBLIC parz::scheduling parz::distributed nlohmann_json::nlohmann_json
  EXPORT ${PARZ_EXPORT_ANALYSIS})
