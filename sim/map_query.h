// The two map questions the metrics ask of a point, behind one interface: which lanes hold it, and
// how far outside the drivable area it lies. MapQuery answers exactly from the map; LatticeMapQuery
// answers from a memo over a 0.1 m lattice, for PDM-Closed, which asks them thousands of times per
// step about nearly the same places.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "data/scenario.h"

namespace tddm::sim {

// Lane indices holding a point (at most 8 kept).
struct LaneSet {
  int n = 0;
  std::array<int, 8> lanes{};
  const int* begin() const { return lanes.data(); }
  const int* end() const { return lanes.data() + n; }
  bool empty() const { return n == 0; }
};

// Both answers about one point.
struct PointFacts {
  LaneSet lanes;
  double outside = 0;  // m outside the drivable area
};

class MapQuery {
 public:
  explicit MapQuery(const data::Map& map) : map_(&map) {}
  virtual ~MapQuery() = default;
  const data::Map& map() const { return *map_; }
  virtual LaneSet lanes_containing(data::Vec2 p) const;
  virtual double outside_drivable(data::Vec2 p) const { return map_->distance_outside_drivable(p); }
  virtual PointFacts facts(data::Vec2 p) const { return {lanes_containing(p), outside_drivable(p)}; }

 private:
  const data::Map* map_;
};

class LatticeMapQuery : public MapQuery {
 public:
  explicit LatticeMapQuery(const data::Map& map, double cell = 0.1) : MapQuery(map), cell_(cell) {}
  LaneSet lanes_containing(data::Vec2 p) const override { return lookup(p).lanes; }
  double outside_drivable(data::Vec2 p) const override { return lookup(p).outside; }
  PointFacts facts(data::Vec2 p) const override { return lookup(p); }
  size_t size() const { return used_; }

 private:
  // The memo: open addressing with linear probing over a power-of-two table, kept at most half full
  // (a node-based map spent more time hashing and chasing pointers than the misses cost).
  struct Slot {
    int64_t key = 0;
    bool used = false;
    PointFacts facts;
  };
  PointFacts lookup(data::Vec2 p) const;
  void grow() const;
  double cell_;
  mutable std::vector<Slot> slots_;
  mutable size_t used_ = 0;
};

}  // namespace tddm::sim
