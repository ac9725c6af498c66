#include "sim/map_query.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace tddm::sim {

LaneSet MapQuery::lanes_containing(data::Vec2 p) const {
  LaneSet set;
  for (int lane : map_->lanes_containing(p))
    if (set.n < int(set.lanes.size())) set.lanes[size_t(set.n++)] = lane;
  return set;
}

namespace {
// A cell key's slot in a table of 2^bits: Fibonacci hashing (the top bits of key x 2^64 / golden
// ratio) spreads neighbouring cells over the table.
size_t slot_of(int64_t key, int bits) { return size_t((uint64_t(key) * 0x9E3779B97F4A7C15ull) >> (64 - bits)); }
int log2_of(size_t power_of_two) { return __builtin_ctzll(power_of_two); }
}  // namespace

PointFacts LatticeMapQuery::lookup(data::Vec2 p) const {
  const int64_t ix = int64_t(std::floor(p.x / cell_)), iy = int64_t(std::floor(p.y / cell_));
  const int64_t key = (ix << 32) ^ (iy & 0xffffffffLL);
  if (2 * (used_ + 1) > slots_.size()) grow();
  const size_t mask = slots_.size() - 1;
  size_t i = slot_of(key, log2_of(slots_.size()));
  for (; slots_[i].used; i = (i + 1) & mask)
    if (slots_[i].key == key) return slots_[i].facts;
  const data::Vec2 center{(double(ix) + 0.5) * cell_, (double(iy) + 0.5) * cell_};
  Slot& slot = slots_[i];
  slot.key = key, slot.used = true;
  slot.facts = {MapQuery::lanes_containing(center), MapQuery::outside_drivable(center)};
  ++used_;
  return slot.facts;
}

void LatticeMapQuery::grow() const {
  std::vector<Slot> old(std::max<size_t>(1024, 2 * slots_.size()));
  old.swap(slots_);
  const size_t mask = slots_.size() - 1;
  const int bits = log2_of(slots_.size());
  for (const Slot& s : old) {
    if (!s.used) continue;
    size_t i = slot_of(s.key, bits);
    while (slots_[i].used) i = (i + 1) & mask;
    slots_[i] = s;
  }
}

}  // namespace tddm::sim
