// One frame on R MPI ranks x T threads. Every rank reads the scene and the volume itself and
// computes the same tiles, estimates and rank plan (parz::distributed). A rank renders its
// initial list with the local policy on its own executor, then, while the plan's pool lasts,
// asks rank 0 for batches; rank 0 serves them from a thread of its own while its main thread
// renders (its own batches it takes from the pool directly). At the end every rank sends
// rank 0 its tasks (the trace), its rendered tiles' pixels and its metrics; rank 0 assembles
// the image (image-space tiles: a copy, no compositing), checks it against the serial render
// and writes the image and run.json.
//
// Errors: a set-up error on any rank (bad scene, unreadable volume, output not writable on
// rank 0) is agreed on by an all-reduce, so every rank stops with a non-zero exit and the
// failing rank prints its message. A failure during the frame prints the rank's message and
// calls MPI_Abort, which ends every rank: no rank is left waiting for a message.
#include "mpi_render.hpp"

#include <mpi.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cstdio>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "commands.hpp"
#include "parz/adapter/kernel_tile_renderer.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/rank_sim.hpp"
#include "parz/distributed/messages.hpp"
#include "parz/analysis/report.hpp"
#include "parz/distributed/strategy.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/output.hpp"

namespace parz::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kTagRequest = 1, kTagBatch = 2, kTagHeader = 3, kTagPixels = 4;

/// Messages and bytes one rank sent.
struct Traffic {
  std::uint64_t messages = 0, bytes = 0;
};

template <class T>
MPI_Datatype mpi_type();
template <>
MPI_Datatype mpi_type<int>() {
  return MPI_INT;
}
template <>
MPI_Datatype mpi_type<double>() {
  return MPI_DOUBLE;
}
template <>
MPI_Datatype mpi_type<float>() {
  return MPI_FLOAT;
}

template <class T>
void send(const std::vector<T>& v, int dest, int tag, Traffic& t) {
  if (v.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw std::runtime_error("a message of " + std::to_string(v.size()) +
                             " values is more than MPI's int count can carry");
  MPI_Send(v.data(), static_cast<int>(v.size()), mpi_type<T>(), dest, tag, MPI_COMM_WORLD);
  ++t.messages;
  t.bytes += v.size() * sizeof(T);
}
/// Wait for a message without spinning: MPI_Probe busy-polls a core, which a rank waiting for
/// work, or rank 0's serving thread, would take from the threads rendering on it (this
/// machine has 2 cores for up to 4 ranks). Polls, then sleeps from 10 us doubling to 200 us.
void probe(int src, int tag, MPI_Status& st) {
  int flag = 0;
  for (int wait_us = 10;; wait_us = std::min(2 * wait_us, 200)) {
    MPI_Iprobe(src, tag, MPI_COMM_WORLD, &flag, &st);
    if (flag) return;
    std::this_thread::sleep_for(std::chrono::microseconds(wait_us));
  }
}

/// A message of unknown length from `src` (MPI_ANY_SOURCE allowed); its source in *from.
template <class T>
std::vector<T> recv(int src, int tag, int* from = nullptr) {
  MPI_Status st;
  probe(src, tag, st);
  int n = 0;
  MPI_Get_count(&st, mpi_type<T>(), &n);
  std::vector<T> v(static_cast<std::size_t>(n));
  MPI_Recv(v.data(), n, mpi_type<T>(), st.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  if (from) *from = st.MPI_SOURCE;
  return v;
}

[[noreturn]] void abort_all(int rank, const std::string& what, int code) {
  std::fprintf(stderr, "parzsweep: error: rank %d: %s\n", rank, what.c_str());
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);  // not reached: MPI_Abort ends the process
}

/// A task as it travels: worker, rendered rect, assigned rect, times, counters, ok.
using dist::kTaskFields;
void pack_task(const sched::TaskRecord& t, std::vector<double>& out) {
  const double f[kTaskFields] = {static_cast<double>(t.worker),
                                 double(t.rect.x0),
                                 double(t.rect.y0),
                                 double(t.rect.x1),
                                 double(t.rect.y1),
                                 double(t.assigned.x0),
                                 double(t.assigned.y0),
                                 double(t.assigned.x1),
                                 double(t.assigned.y1),
                                 t.start_s,
                                 t.end_s,
                                 double(t.counters.points),
                                 double(t.counters.faces),
                                 double(t.counters.fragments),
                                 double(t.counters.segments),
                                 double(t.counters.early_terminated),
                                 t.ok ? 1.0 : 0.0};
  out.insert(out.end(), f, f + kTaskFields);
}
sched::TaskRecord unpack_task(const double* f) {
  sched::TaskRecord t;
  auto i = [&](int k) { return static_cast<int>(f[k]); };
  auto u = [&](int k) { return static_cast<std::uint64_t>(f[k]); };
  t.worker = i(0);
  t.rect = {i(1), i(2), i(3), i(4)};
  t.assigned = {i(5), i(6), i(7), i(8)};
  t.start_s = f[9];
  t.end_s = f[10];
  t.counters = {u(11), u(12), u(13), u(14), u(15)};
  t.ok = f[16] != 0;
  return t;
}

/// What one rank did, as rank 0 reports it.
struct RankRecord {
  double setup_s = 0, frame_s = 0, load_s = 0, classify_s = 0, broadcast_s = -1;
  std::uint64_t tiles = 0, batches = 0;
  Traffic sent;
  analysis::RankTrace part;  // workers numbered within the rank
};

}  // namespace

int cmd_render_mpi(const MpiRenderArgs& a, int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const auto clock0 = std::chrono::steady_clock::now();
  auto now = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock0).count(); };

  // --- set-up on every rank, agreed on before the frame --------------------------------
  std::unique_ptr<RenderJob> job;
  std::string err;
  int err_code = kExitInput;
  try {
    if (provided < MPI_THREAD_SERIALIZED)
      throw std::runtime_error("the MPI library gives no thread support (MPI_THREAD_SERIALIZED or better needed)");
    if (a.fail_rank >= ranks)
      throw std::invalid_argument("--fail-rank " + std::to_string(a.fail_rank) + ": the job has ranks 0.." +
                                  std::to_string(ranks - 1));
    if (rank == 0) {
      if (!a.out.empty()) check_output_path(a.out, {".png", ".exr"});
      if (!a.report.empty()) check_output_path(a.report, {".json"});
    }
    json j = read_scene_or_volume(a.scene);
    for (const auto& s : a.sets) sweep::apply_override(j, s);
    job = std::make_unique<RenderJob>(j, fs::absolute(a.scene).parent_path(), a.scene);
  } catch (const parz::OutputError& e) {
    err = e.what();
    err_code = kExitOutput;
  } catch (const std::exception& e) {
    err = e.what();
  }
  const double setup_s = now();
  int ok = err.empty() ? 1 : 0, all_ok = 0;
  MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (!all_ok) {
    if (!ok) std::fprintf(stderr, "parzsweep: error: rank %d: %s\n", rank, err.c_str());
    int code = ok ? 0 : err_code, worst = 0;  // every rank exits with the failing rank's code
    MPI_Allreduce(&code, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    if (ok && rank == 0)
      std::fprintf(stderr, "parzsweep: error: rank 0: stopping: set-up failed on another rank (above)\n");
    MPI_Finalize();
    return worst;
  }

  // What broadcasting the volume would cost instead of every rank reading it: rank 0's read
  // plus this, against each rank's own read (load_s). Measured, not used: the samples are the same.
  double broadcast_s = -1;
  if (a.measure_broadcast) {
    std::vector<float> samples = job->volume().samples;
    MPI_Barrier(MPI_COMM_WORLD);
    const double b0 = now();
    MPI_Bcast(samples.data(), static_cast<int>(samples.size()), MPI_FLOAT, 0, MPI_COMM_WORLD);
    broadcast_s = now() - b0;
  }

  // --- the frame -------------------------------------------------------------------------
  const sweep::Scene& scene = job->scene();
  const int W = scene.width, H = scene.height, T = a.opts.threads;
  sweep::Image image(W, H);
  sweep::Frame frame(job->classification(), job->camera(), scene.render);
  adapter::KernelTileRenderer renderer(frame, image);
  const auto tiles = sched::make_fitting_tiles(W, H, a.opts.tiles);
  const auto strategy = dist::builtin_strategies().resolve(a.distribute);
  const auto estimates = renderer.estimate_costs(tiles);
  const dist::RankPlan plan = strategy.plan(tiles, estimates, ranks);
  const auto& reg = policies::builtin_registry();
  auto policy = reg.create(a.opts.policy.empty() ? reg.default_policy : a.opts.policy);
  sched::Executor executor(T);
  {  // the executor's threads start now, not in the frame (a renderer keeps them between frames)
    const std::vector<sched::Rect> none;
    executor.run(*policy, renderer, none);
  }

  RankRecord me;
  me.setup_s = setup_s;
  me.load_s = job->load_s();
  me.classify_s = job->classify_s();
  me.broadcast_s = broadcast_s;
  std::vector<std::size_t> rendered;
  MPI_Barrier(MPI_COMM_WORLD);  // the frame starts together: per-rank times share an origin
  const double frame_t0 = now();
  auto injected_failure = [&] {  // --fail-rank, for testing the failure path
    return std::runtime_error("injected failure (--fail-rank " + std::to_string(rank) + ") after " +
                              std::to_string(rendered.size()) + " tiles");
  };
  auto render_list = [&](const std::vector<std::size_t>& idx) {
    if (idx.empty()) return;
    std::vector<sched::Rect> rects;
    for (const auto i : idx) rects.push_back(tiles[i]);
    const double off = now() - frame_t0;
    sched::Trace tr = executor.run(*policy, renderer, rects);
    if (tr.failed) throw std::runtime_error("the frame failed: " + tr.failure);
    for (auto t : tr.tasks) {
      t.start_s += off;
      t.end_s += off;
      me.part.tasks.push_back(t);
    }
    for (auto e : tr.events) {
      e.t_s += off;
      me.part.events.push_back(e);
    }
    rendered.insert(rendered.end(), idx.begin(), idx.end());
    me.tiles += idx.size();
    if (a.fail_rank == rank) throw injected_failure();
  };

  // a request takes `batch` tiles per thread of the rank (every rank has T), so that a batch
  // keeps the rank's threads busy: each batch is one run of the local policy
  std::mutex pool_mu;
  std::size_t pool_next = 0;
  auto take_batch = [&] {
    std::lock_guard l(pool_mu);
    std::vector<int> b;
    for (; pool_next < plan.pool.size() && b.size() < plan.batch * static_cast<std::size_t>(T); ++pool_next)
      b.push_back(static_cast<int>(plan.pool[pool_next]));
    return b;
  };
  Traffic server_sent;  // rank 0's batches (its server thread's own count: no sharing)
  std::thread server;
  try {
    const bool serve = !plan.pool.empty() && ranks > 1;
    if (rank == 0 && serve)
      server = std::thread([&] {
        int finished = 0;
        while (finished < ranks - 1) {
          int from = 0;
          recv<int>(MPI_ANY_SOURCE, kTagRequest, &from);
          const auto b = take_batch();
          send(b, from, kTagBatch, server_sent);
          if (b.empty()) ++finished;  // that rank asks no more
        }
      });
    render_list(plan.initial[static_cast<std::size_t>(rank)]);
    if (rank == 0) {
      for (auto b = take_batch(); !b.empty(); b = take_batch()) {
        ++me.batches;
        render_list(std::vector<std::size_t>(b.begin(), b.end()));
      }
    } else if (serve) {
      for (;;) {
        send(std::vector<int>{rank}, 0, kTagRequest, me.sent);
        const auto b = recv<int>(0, kTagBatch);
        if (b.empty()) break;
        ++me.batches;
        render_list(std::vector<std::size_t>(b.begin(), b.end()));
      }
    }
    // a failing rank that got no tile (rank 0 may take the whole pool first on a loaded
    // machine) fails at the end of its work instead, still before the results are gathered
    if (a.fail_rank == rank && rendered.empty()) throw injected_failure();
  } catch (const std::exception& e) {
    abort_all(rank, e.what(), kExitInternal);
  }
  if (server.joinable()) server.join();
  me.frame_s = now() - frame_t0;
  me.sent.messages += server_sent.messages;
  me.sent.bytes += server_sent.bytes;

  // --- results to rank 0 -----------------------------------------------------------------
  if (rank != 0) {
    std::vector<float> px;
    for (const auto i : rendered) {
      const auto& r = tiles[i];
      for (int y = r.y0; y < r.y1; ++y) px.insert(px.end(), image.pixel(r.x0, y), image.pixel(r.x0, y) + 4 * r.width());
    }
    std::vector<double> head = {me.setup_s,
                                me.frame_s,
                                me.load_s,
                                me.classify_s,
                                double(me.tiles),
                                double(me.batches),
                                0,
                                0,
                                double(me.part.tasks.size()),
                                double(rendered.size()),
                                double(me.part.events.size()),
                                me.broadcast_s};
    assert(head.size() == dist::kResultHeaderFields);
    for (const auto& t : me.part.tasks) pack_task(t, head);
    for (const auto i : rendered) head.push_back(static_cast<double>(i));
    for (const auto& e : me.part.events) {
      const double f[dist::kEventFields] = {double(static_cast<int>(e.kind)),
                                            double(e.worker),
                                            double(e.other),
                                            double(e.rect.x0),
                                            double(e.rect.y0),
                                            double(e.rect.x1),
                                            double(e.rect.y1),
                                            e.t_s};
      head.insert(head.end(), f, f + dist::kEventFields);
    }
    // the two result messages count as sent too
    head[6] = static_cast<double>(me.sent.messages + 2);
    head[7] = static_cast<double>(me.sent.bytes + head.size() * sizeof(double) + px.size() * sizeof(float));
    try {
      Traffic t;
      send(head, 0, kTagHeader, t);
      send(px, 0, kTagPixels, t);
    } catch (const std::exception& e) {
      abort_all(rank, e.what(), kExitInternal);
    }
    MPI_Finalize();
    return 0;
  }

  std::vector<RankRecord> recs(static_cast<std::size_t>(ranks));
  recs[0] = me;
  for (int r = 1; r < ranks; ++r) {
    const auto head = recv<double>(r, kTagHeader);
    const auto px = recv<float>(r, kTagPixels);
    RankRecord& rr = recs[static_cast<std::size_t>(r)];
    rr.setup_s = head[0];
    rr.frame_s = head[1];
    rr.load_s = head[2];
    rr.classify_s = head[3];
    rr.tiles = static_cast<std::uint64_t>(head[4]);
    rr.batches = static_cast<std::uint64_t>(head[5]);
    rr.sent = {static_cast<std::uint64_t>(head[6]), static_cast<std::uint64_t>(head[7])};
    const auto ntasks = static_cast<std::size_t>(head[8]), nrect = static_cast<std::size_t>(head[9]),
               nev = static_cast<std::size_t>(head[10]);
    rr.broadcast_s = head[11];
    std::size_t at = dist::kResultHeaderFields;
    for (std::size_t k = 0; k < ntasks; ++k, at += kTaskFields) rr.part.tasks.push_back(unpack_task(head.data() + at));
    std::size_t p = 0;
    for (std::size_t k = 0; k < nrect; ++k) {
      const auto& rect = tiles[static_cast<std::size_t>(head[at++])];
      for (int y = rect.y0; y < rect.y1; ++y, p += 4 * static_cast<std::size_t>(rect.width()))
        std::copy(px.begin() + static_cast<std::ptrdiff_t>(p),
                  px.begin() + static_cast<std::ptrdiff_t>(p + 4 * static_cast<std::size_t>(rect.width())),
                  image.pixel(rect.x0, y));
    }
    for (std::size_t k = 0; k < nev; ++k, at += dist::kEventFields) {
      const double* f = head.data() + at;
      rr.part.events.push_back({static_cast<sched::EventKind>(static_cast<int>(f[0])),
                                static_cast<int>(f[1]),
                                static_cast<int>(f[2]),
                                {int(f[3]), int(f[4]), int(f[5]), int(f[6])},
                                f[7]});
    }
  }
  MPI_Finalize();

  // --- the merged trace: worker r * T + w for worker w of rank r -------------------------
  std::vector<analysis::RankTrace> parts;
  double frame_s = 0;
  for (const auto& rr : recs) {
    parts.push_back(rr.part);
    frame_s = std::max(frame_s, rr.frame_s);
  }
  sched::Trace trace = analysis::merge_rank_traces(parts, T, policy->name());
  trace.frame_s = frame_s;

  const auto metrics = analysis::frame_metrics(trace);
  json r = analysis::run_record(trace, *policy, {"real", scene.source, W, H, a.opts.tiles, tiles.size()});
  r["threads_per_rank"] = T;
  r["ranks"] = ranks;
  r["distribute"] = strategy.spec();
  r["load_s"] = job->load_s();
  r["classify_s"] = job->classify_s();
  r["active_cells"] = job->classification().active_cells();
  json per_rank = json::array();
  std::uint64_t msgs = 0, bytes = 0;
  for (int k = 0; k < ranks; ++k) {
    const RankRecord& rr = recs[static_cast<std::size_t>(k)];
    double busy = 0;
    for (const auto& t : rr.part.tasks) busy += t.end_s - t.start_s;
    per_rank.push_back({{"rank", k},
                        {"setup_s", rr.setup_s},
                        {"load_s", rr.load_s},
                        {"classify_s", rr.classify_s},
                        {"frame_s", rr.frame_s},
                        {"busy_s", busy},
                        {"tiles", rr.tiles},
                        {"tasks", rr.part.tasks.size()},
                        {"batches", rr.batches},
                        {"messages_sent", rr.sent.messages},
                        {"bytes_sent", rr.sent.bytes}});
    if (rr.broadcast_s >= 0) per_rank.back()["broadcast_s"] = rr.broadcast_s;
    msgs += rr.sent.messages;
    bytes += rr.sent.bytes;
  }
  r["per_rank"] = per_rank;
  r["messages"] = {{"count", msgs}, {"bytes", bytes}};
  if (a.opts.check) r["error"] = serial_error_json(image, job->serial());
  std::printf("%s: %dx%d, %d ranks x %d threads, distribute %s, policy %s, tiles %s (%zu)\n", a.scene.c_str(), W, H,
              ranks, T, strategy.spec().c_str(), policy->name().c_str(), a.opts.tiles.str().c_str(), tiles.size());
  std::printf("frame %.2f ms, makespan %.2f ms, makespan/LB %.3f, efficiency %.3f, messages %llu (%llu bytes)\n",
              1e3 * frame_s, 1e3 * metrics.makespan_s, r["makespan_over_lb"].get<double>(),
              r["efficiency"].get<double>(), static_cast<unsigned long long>(msgs),
              static_cast<unsigned long long>(bytes));
  for (const auto& pr : per_rank)
    std::printf("  rank %d: %llu tiles, busy %.2f ms, set-up %.2f ms\n", pr["rank"].get<int>(),
                static_cast<unsigned long long>(pr["tiles"].get<std::uint64_t>()), 1e3 * pr["busy_s"].get<double>(),
                1e3 * pr["setup_s"].get<double>());
  if (r.contains("error"))
    std::printf("image vs serial render: %s (max abs %.3g)\n",
                r["error"]["identical"].get<bool>() ? "bit-identical" : "DIFFERENT",
                r["error"]["max_abs"].get<double>());
  try {
    write_render_outputs(image, scene, a.out, a.png_alpha, r, a.report);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parzsweep: error: rank 0: %s\n", e.what());
    return kExitOutput;
  }
  if (!a.out.empty()) std::printf("wrote %s\n", a.out.c_str());
  if (!a.report.empty()) std::printf("wrote %s\n", a.report.c_str());
  if (r.contains("error") && !r["error"]["identical"].get<bool>()) {
    std::fprintf(stderr, "parzsweep: internal error: the distributed image differs from the serial one\n");
    return kExitInternal;
  }
  return 0;
}

}  // namespace parz::app
