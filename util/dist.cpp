// The process group over MPI (when built with it and launched by mpirun/srun), or one process.
#include "util/dist.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <omp.h>

#include "util/error.h"

#ifdef TDDM_WITH_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only: MPI's deprecated C++ bindings need another library
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace tddm::dist {

namespace {

Group g_world;
double g_comm_seconds = 0;
char g_term_message[160] = "";

// Times one collective into g_comm_seconds.
struct CommTimer {
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  ~CommTimer() { g_comm_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); }
};

// out[i] = shard(0)[i] + shard(1)[i] + ... + shard(S-1)[i], added in that order from zero (the bits
// depend on S only); rows split over threads when the vector is long enough to pay for a team.
template <class Shard>
void sum_in_shard_order(int S, int64_t n, Shard shard, float* out) {
#pragma omp parallel for schedule(static) if (n >= (int64_t(1) << 16) && !omp_in_parallel())
  for (int64_t i = 0; i < n; ++i) {
    float acc = 0;
    for (int s = 0; s < S; ++s) acc += shard(s)[i];
    out[i] = acc;
  }
}

// mpirun ends the other ranks with SIGTERM when one fails: say so in tddm's words, naming this rank.
extern "C" void on_sigterm(int) {
  const ssize_t ignored = ::write(2, g_term_message, std::strlen(g_term_message));
  (void)ignored;
  ::_exit(143);
}

#ifdef TDDM_WITH_MPI
void check_mpi(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(code, text, &len);
  std::fprintf(stderr, "tddm: error: %s%s failed: %.*s (did another rank of the job die?)\n", rank_prefix().c_str(), what,
               len, text);
  abort_job(1);
}

int as_count(size_t n, const char* what) {
  TDDM_CHECK(n <= size_t(INT_MAX), what, ": ", n, " elements exceed MPI's int count");
  return int(n);
}
#endif

}  // namespace

bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) return true;
  return false;
}

Session::Session(int* argc, char*** argv) {
  if (!launched_by_mpi()) return;
#ifdef TDDM_WITH_MPI
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);  // only the main thread calls MPI
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);     // failures become tddm's own one line
  MPI_Comm_rank(MPI_COMM_WORLD, &g_world.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_world.size);
  g_world.mpi = true;
  // Ranks on this machine share its cores: unless OMP_NUM_THREADS says otherwise, each rank's default
  // ("all cores", threads = 0) is its share, so that 2 ranks on 2 cores do not run 4 spinning threads.
  MPI_Comm node;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, g_world.rank, MPI_INFO_NULL, &node);
  MPI_Comm_size(node, &g_world.local_size);
  MPI_Comm_free(&node);
  if (!std::getenv("OMP_NUM_THREADS"))
    omp_set_num_threads(std::max(1, omp_get_num_procs() / std::max(1, g_world.local_size)));
  std::snprintf(g_term_message, sizeof g_term_message,
                "tddm: error: rank %d of %d: ended by the launcher (another rank of the job failed or was killed)\n",
                g_world.rank, g_world.size);
  std::signal(SIGTERM, on_sigterm);
#else
  (void)argc, (void)argv;
  std::fprintf(stderr, "tddm: warning: started by an MPI launcher, but this build has no MPI (TDDM_MPI off): every "
                       "process runs alone\n");
#endif
}

Session::~Session() {
#ifdef TDDM_WITH_MPI
  if (g_world.mpi) MPI_Finalize();
#endif
}

const Group& world() { return g_world; }

std::string rank_prefix() { return g_world.size > 1 ? cat("rank ", g_world.rank, " of ", g_world.size, ": ") : ""; }

void abort_job(int code) {
  std::fflush(stderr);
  std::fflush(stdout);
#ifdef TDDM_WITH_MPI
  if (g_world.mpi && g_world.size > 1) {
    std::signal(SIGTERM, SIG_DFL);  // this rank's own message is out: no second one
    MPI_Abort(MPI_COMM_WORLD, code);
  }
#endif
  std::exit(code);
}

void barrier() {
#ifdef TDDM_WITH_MPI
  if (g_world.size > 1) {
    CommTimer t;
    check_mpi(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");
  }
#endif
}

void broadcast(void* data, size_t bytes, int root) {
#ifdef TDDM_WITH_MPI
  if (g_world.size > 1) {
    CommTimer t;
    check_mpi(MPI_Bcast(data, as_count(bytes, "broadcast"), MPI_BYTE, root, MPI_COMM_WORLD), "MPI_Bcast");
  }
#else
  (void)data, (void)bytes, (void)root;
#endif
}

void allgather(const void* send, size_t bytes, void* recv) {
  if (g_world.size == 1) {
    std::memcpy(recv, send, bytes);
    return;
  }
#ifdef TDDM_WITH_MPI
  CommTimer t;
  const int n = as_count(bytes, "allgather");
  check_mpi(MPI_Allgather(send, n, MPI_BYTE, recv, n, MPI_BYTE, MPI_COMM_WORLD), "MPI_Allgather");
#endif
}

std::vector<char> allgatherv(const std::string& send) {
  const int K = g_world.size;
  std::vector<uint64_t> lengths(static_cast<size_t>(K));
  const uint64_t mine = send.size();
  allgather(&mine, sizeof mine, lengths.data());
  std::vector<char> out;
  size_t total = 0;
  for (uint64_t l : lengths) total += l;
  out.resize(total);
  if (K == 1) {
    std::memcpy(out.data(), send.data(), send.size());
    return out;
  }
#ifdef TDDM_WITH_MPI
  CommTimer t;
  std::vector<int> counts(static_cast<size_t>(K)), offsets(static_cast<size_t>(K));
  size_t at = 0;
  for (int r = 0; r < K; ++r) counts[r] = as_count(lengths[r], "allgatherv"), offsets[r] = as_count(at, "allgatherv"), at += lengths[r];
  check_mpi(MPI_Allgatherv(send.data(), as_count(send.size(), "allgatherv"), MPI_BYTE, out.data(), counts.data(),
                           offsets.data(), MPI_BYTE, MPI_COMM_WORLD),
            "MPI_Allgatherv");
#endif
  return out;
}

void ordered_shard_sum(const std::vector<const float*>& local, int first_shard, int total_shards, int64_t n, float* out) {
  const int K = g_world.size, L = int(local.size()), S = total_shards;
  TDDM_CHECK(L * K == S && first_shard == g_world.rank * L, "ordered_shard_sum: rank ", g_world.rank, " holds shards [",
             first_shard, ", ", first_shard + L, ") of ", S, "; each of the ", K, " ranks must hold ", S / std::max(1, K),
             " consecutive ones");
  if (K == 1) {
    sum_in_shard_order(S, n, [&](int s) { return local[size_t(s)]; }, out);
    return;
  }
#ifdef TDDM_WITH_MPI
  CommTimer t;
  auto slice_begin = [&](int q) { return int64_t(q) * n / K; };
  const int me = g_world.rank;
  const int64_t mine = slice_begin(me + 1) - slice_begin(me);
  // Send: for each destination q, this rank's L shards' slice q, shard after shard.
  // Buffers kept between calls (only the main thread calls MPI): a fresh 2 x 18 MB each step of the
  // paper model costs page faults and zeroing comparable to the exchange itself.
  static std::vector<float> send_buffer, recv_buffer, summed_buffer;
  auto at_least = [](std::vector<float>& v, size_t size) {
    if (v.size() < size) v.resize(size);
    return v.data();
  };
  // One shard per rank (the usual cluster layout) is already laid out slice after slice in
  // destination order: it is sent as it is, without the packing copy.
  float* send = L == 1 ? nullptr : at_least(send_buffer, size_t(n) * size_t(L));
  float* recv = at_least(recv_buffer, size_t(mine) * size_t(S));
  float* summed = at_least(summed_buffer, size_t(mine));
  std::vector<int> send_counts(static_cast<size_t>(K)), send_offsets(static_cast<size_t>(K)), recv_counts(static_cast<size_t>(K)), recv_offsets(static_cast<size_t>(K));
  size_t at = 0;
  for (int q = 0; q < K; ++q) {
    const int64_t b = slice_begin(q), len = slice_begin(q + 1) - b;
    send_offsets[q] = as_count(at, "ordered_shard_sum");
    if (send)
      for (int l = 0; l < L; ++l) std::memcpy(send + at + size_t(l) * size_t(len), local[size_t(l)] + b, size_t(len) * sizeof(float));
    else
      send_offsets[q] = as_count(size_t(b), "ordered_shard_sum");
    at += size_t(len) * size_t(L);
    send_counts[q] = as_count(size_t(len) * size_t(L), "ordered_shard_sum");
    recv_counts[q] = as_count(size_t(mine) * size_t(L), "ordered_shard_sum");
    recv_offsets[q] = as_count(size_t(q) * size_t(mine) * size_t(L), "ordered_shard_sum");
  }
  check_mpi(MPI_Alltoallv(send ? send : local[0], send_counts.data(), send_offsets.data(), MPI_FLOAT, recv, recv_counts.data(),
                          recv_offsets.data(), MPI_FLOAT, MPI_COMM_WORLD),
            "MPI_Alltoallv");
  // recv holds, source rank after source rank, each of its shards' slice `me`: shard order, since
  // ranks own consecutive blocks of shards in rank order.
  sum_in_shard_order(S, mine, [&](int s) { return recv + size_t(s) * size_t(mine); }, summed);
  std::vector<int> counts(static_cast<size_t>(K)), offsets(static_cast<size_t>(K));
  for (int q = 0; q < K; ++q)
    counts[q] = as_count(size_t(slice_begin(q + 1) - slice_begin(q)), "ordered_shard_sum"),
    offsets[q] = as_count(size_t(slice_begin(q)), "ordered_shard_sum");
  check_mpi(MPI_Allgatherv(summed, counts[size_t(me)], MPI_FLOAT, out, counts.data(), offsets.data(), MPI_FLOAT,
                           MPI_COMM_WORLD),
            "MPI_Allgatherv");
#endif
}

namespace {

// Median seconds of `reps` rounds of round(buffer, n) between ranks 0 and 1 (after one warm-up
// round; the other ranks wait), broadcast to every rank.
template <class Round>
double timed_rounds(size_t bytes, int reps, double per_round, Round round) {
  std::vector<char> buf(2 * std::max<size_t>(bytes, 1));
  std::vector<double> times;
#ifdef TDDM_WITH_MPI
  const int n = as_count(bytes, "pingpong");
  for (int r = 0; r < reps + 1; ++r) {
    check_mpi(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");
    const double t0 = MPI_Wtime();
    if (g_world.rank < 2) round(buf.data(), n);
    if (r > 0) times.push_back((MPI_Wtime() - t0) * per_round);
  }
  double t = 0;
  if (g_world.rank == 0) {
    std::sort(times.begin(), times.end());
    t = times[times.size() / 2];
  }
  check_mpi(MPI_Bcast(&t, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD), "MPI_Bcast");
  return t;
#else
  (void)reps, (void)per_round, (void)round;
  return 0;
#endif
}

}  // namespace

double pingpong_seconds(size_t bytes, int reps) {
  TDDM_CHECK(g_world.size >= 2, "pingpong: needs 2 ranks or more (run under mpirun)");
  return timed_rounds(bytes, reps, 0.5, [](char* buf, int n) {
#ifdef TDDM_WITH_MPI
    if (g_world.rank == 0) {
      check_mpi(MPI_Send(buf, n, MPI_BYTE, 1, 7, MPI_COMM_WORLD), "MPI_Send");
      check_mpi(MPI_Recv(buf, n, MPI_BYTE, 1, 7, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
    } else {
      check_mpi(MPI_Recv(buf, n, MPI_BYTE, 0, 7, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
      check_mpi(MPI_Send(buf, n, MPI_BYTE, 0, 7, MPI_COMM_WORLD), "MPI_Send");
    }
#else
    (void)buf, (void)n;
#endif
  });
}

double exchange_seconds(size_t bytes, int reps) {
  TDDM_CHECK(g_world.size >= 2, "exchange: needs 2 ranks or more (run under mpirun)");
  return timed_rounds(bytes, reps, 1.0, [](char* buf, int n) {
#ifdef TDDM_WITH_MPI
    const int peer = 1 - g_world.rank;
    check_mpi(MPI_Sendrecv(buf, n, MPI_BYTE, peer, 8, buf + n, n, MPI_BYTE, peer, 8, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
              "MPI_Sendrecv");
#else
    (void)buf, (void)n;
#endif
  });
}

double comm_seconds() { return g_comm_seconds; }

double take_comm_seconds() {
  const double s = g_comm_seconds;
  g_comm_seconds = 0;
  return s;
}

}  // namespace tddm::dist
