// The process group: one process (rank 0 of 1) unless the binary was started by an MPI launcher
// (mpirun, srun), in which case MPI is initialized and the collectives below go over it.
//
//   int main(int argc, char** argv) { dist::Session mpi(&argc, &argv); ... }
//   const dist::Group& g = dist::world();   // g.rank, g.size
//   dist::ordered_shard_sum(local, first_shard, total_shards, n, out);   // same bits as one process
//
// The header names no MPI type, so only util/dist.cpp sees <mpi.h>; a build without MPI (the CMake
// option TDDM_MPI off, or OpenMPI absent) runs every collective as its one-process case.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tddm::dist {

struct Group {
  int rank = 0, size = 1;
  int local_size = 1;  // ranks on this machine (they split its cores: see Session)
  bool mpi = false;  // MPI was initialized (started by a launcher)
};

// Whether an MPI launcher started this process (its environment variables), whatever the build.
bool launched_by_mpi();

// Initializes MPI when launched by one (and built with it); finalizes at scope exit.
class Session {
 public:
  Session(int* argc, char*** argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

const Group& world();
// "rank R of K: " under MPI, "" otherwise: the prefix of every error a rank reports.
std::string rank_prefix();

// Ends every rank of the job now (MPI_Abort), after this rank's message has been printed; under one
// process it exits with `code`.
[[noreturn]] void abort_job(int code);

// ---- collectives (each rank calls them in the same order) ----
void barrier();
// Rank `root`'s bytes on every rank.
void broadcast(void* data, size_t bytes, int root = 0);
// Every rank's `bytes` bytes, in rank order, on every rank (recv holds size * bytes).
void allgather(const void* send, size_t bytes, void* recv);
// Variable-length: every rank's bytes, concatenated in rank order.
std::vector<char> allgatherv(const std::string& send);

// The sum of S = total_shards vectors of n floats, shard s held by the rank that owns it (ranks own
// equal contiguous blocks of S / size shards, in rank order; `local` holds this rank's, first_shard
// its first index), into out[n] on every rank. Element i is summed as one process sums it,
// acc = 0; for s in 0..S-1: acc += shard_s[i], so the bits do not depend on the number of ranks.
// How: an all-to-all hands rank q every shard's slice q of the parameters, q sums its slice in shard
// order, an all-gather returns the sums (bytes per rank: 4 n (K-1)/K (S/K + 1)).
void ordered_shard_sum(const std::vector<const float*>& local, int first_shard, int total_shards, int64_t n, float* out);

// One-way time of a message of `bytes` between ranks 0 and 1 (median of `reps` ping-pongs; the other
// ranks wait): the latency and bandwidth an analytic model of the collectives is built from.
double pingpong_seconds(size_t bytes, int reps);
// Ranks 0 and 1 send each other `bytes` at once (MPI_Sendrecv): what each step of an all-to-all or
// all-gather does, with both directions sharing the transport (median of `reps`).
double exchange_seconds(size_t bytes, int reps);

// Seconds spent inside the collectives above since the last call (per-step communication time).
double take_comm_seconds();
// The same running total, not reset: the difference around one call times that call alone.
double comm_seconds();

}  // namespace tddm::dist
