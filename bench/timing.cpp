#include "bench/timing.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "util/error.h"

namespace tddm::bench {

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

BusyCore::BusyCore() {
  pid_ = int(fork());
  TDDM_CHECK(pid_ >= 0, "bench: cannot fork the process that keeps a core busy");
  if (pid_ == 0) {  // the child only spins: nothing here may take a lock another thread held at fork
    volatile unsigned long x = 0;
    for (;;) x = x + 1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // let the scheduler place it
}

BusyCore::~BusyCore() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
}

}  // namespace tddm::bench
