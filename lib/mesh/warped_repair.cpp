#include "mesh/warped_repair.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "mesh/cell_adjacency.h"
#include "mesh/cell_geometry.h"

namespace hv {

namespace {

// A quad's cut relative to the rule: 0 the rule's diagonal, 1 the other one, 2 a centre point.
using QuadState = int8_t;
constexpr QuadState kRule = 0, kOther = 1, kCentre = 2;

enum class Status : uint8_t { good, pending, repaired, dropped };

struct Quad {
  int face = -1;
  QuadKey key{};
  QuadState state = kRule;  // as cut now
  int64_t neighbour = -1;
  bool locked = false;  // a triangle of another cell lies on it: its cut cannot change
};

// Tentative changes to quad cuts while one cell's options are tried: the cell's own (at most
// 6) and those of the neighbours that follow it (at most 6 each).
struct Change {
  QuadKey key{};
  QuadState before = kRule, after = kRule;
};
struct Overlay {
  std::vector<Change> changes;
};

// A neighbour's new split and the changes it made to its own free faces.
struct Follower {
  uint64_t cell = 0;
  CellSplit split;
  std::vector<Change> changes;
};

FaceCut to_face_cut(QuadState state, const int32_t* global, const int* face_nodes) {
  const FaceCut rule = rule_cut(global, face_nodes);
  if (state == kCentre) return FaceCut::centre;
  return state == kOther ? other_diagonal(rule) : rule;
}

class Repairer {
 public:
  Repairer(const NearBodyBlock& block, const std::vector<double>& volumes, RepairResult& result)
      : block_(block),
        volumes_(volumes),
        result_(result),
        point_cells_(build_point_cells(block)),
        status_(block.cell_count(), Status::good) {}

  void mark_pending(uint64_t cell) { status_[cell] = Status::pending; }

  // Faces of `cell` that nobody must follow now: on the block boundary or shared with a cell
  // still to be repaired. The fewer a cell has, the fewer ways it has out.
  int free_faces(uint64_t cell) const {
    CellType type;
    int32_t global[8];
    Vec3d points[kSplitPoints];
    load_split_cell(block_, cell, type, global, points);
    int count = 0;
    for (const Quad& q : quads_of(cell, type, global)) count += !q.locked && !must_follow(q);
    return count;
  }

  void repair(uint64_t cell) {
    CellType type;
    int32_t global[8];
    Vec3d points[kSplitPoints];
    load_split_cell(block_, cell, type, global, points);
    // A flat or inverted cell (by VTK's measure) is tried too: where some cuts make its
    // triangulated boundary enclose positive tetrahedra, those tile it as well as any.
    std::vector<Quad> quads = quads_of(cell, type, global);
    // 1: other diagonals and corners, no new point anywhere; 2: a centre point, faces changed
    // only on the block boundary; 3: any cuts, face points, and points in the neighbours.
    for (int pass = 1; pass <= 3; ++pass)
      if (try_pass(cell, type, global, points, quads, pass)) return;
    drop(cell, !(volumes_[cell] > flat_cell_volume(type, points)));
  }

 private:
  void drop(uint64_t cell, bool inverted) {
    status_[cell] = Status::dropped;
    result_.splits[cell] = CellSplit{};
    ++result_.dropped;
    if (inverted) ++result_.inverted;
  }

  QuadState state_of(const QuadKey& key, const Overlay* overlay) const {
    if (overlay != nullptr)
      for (const Change& c : overlay->changes)
        if (c.key == key) return c.after;
    const auto it = result_.cuts.find(key);
    if (it == result_.cuts.end()) return kRule;
    return it->second == QuadCut::centre ? kCentre : kOther;
  }

  FaceCuts cuts_of(CellType type, const int32_t* global, const Overlay* overlay) const {
    const CellFaces& faces = cell_faces(type);
    FaceCuts cuts;
    for (int f = 0; f < faces.count; ++f) {
      if (faces.size[f] != 4) continue;
      cuts.cut[f] =
          to_face_cut(state_of(quad_key(global, faces.nodes[f]), overlay), global, faces.nodes[f]);
    }
    return cuts;
  }

  std::vector<Quad> quads_of(uint64_t cell, CellType type, const int32_t* global) const {
    const CellFaces& faces = cell_faces(type);
    std::vector<Quad> quads;
    for (int f = 0; f < faces.count; ++f) {
      if (faces.size[f] != 4) continue;
      Quad q;
      q.face = f;
      q.key = quad_key(global, faces.nodes[f]);
      q.state = state_of(q.key, nullptr);
      int32_t ids[4];
      for (int i = 0; i < 4; ++i) ids[i] = global[faces.nodes[f][i]];
      const FaceNeighbour n = face_neighbour(block_, point_cells_, cell, ids, 4);
      q.neighbour = n.cell;
      q.locked = n.touched_by_triangle;
      quads.push_back(q);
    }
    return quads;
  }

  // A neighbour that must cut the face the same way: one with tetrahedra that are not going
  // to be redone (a pending warped cell is repaired later with the cuts as they are then).
  bool must_follow(const Quad& q) const {
    return q.neighbour >= 0 && (status_[static_cast<size_t>(q.neighbour)] == Status::good ||
                                status_[static_cast<size_t>(q.neighbour)] == Status::repaired);
  }

  // Whether `cell`'s present split uses its centre point.
  bool has_cell_point(uint64_t cell) const {
    const auto it = result_.splits.find(cell);
    if (it != result_.splits.end()) return it->second.cell_point;
    CellType type;
    int32_t global[8];
    Vec3d points[kSplitPoints];
    load_split_cell(block_, cell, type, global, points);
    const double min_volume = min_split_volume(type, points, volumes_[cell]);
    return !(smallest_tet_volume(rule_split(type, global), points) > min_volume);
  }

  // Whether `cell` splits positively with the cuts of `overlay`, changing if need be its
  // faces that nobody else must follow (not those shared with `leader`, the cell being
  // repaired), fewest changes first.
  bool follow(uint64_t cell, uint64_t leader, const Overlay& overlay, bool allow_point,
              Follower& out) const {
    CellType type;
    int32_t global[8];
    Vec3d points[kSplitPoints];
    load_split_cell(block_, cell, type, global, points);
    const bool point = allow_point || has_cell_point(cell);
    const double min_volume = min_split_volume(type, points, volumes_[cell]);
    std::vector<Quad> free;
    for (const Quad& q : quads_of(cell, type, global)) {
      bool in_overlay = false;
      for (const Change& c : overlay.changes) in_overlay |= c.key == q.key;
      if (!in_overlay && !q.locked && !must_follow(q) && q.neighbour != int64_t(leader))
        free.push_back(q);
    }
    const int states = allow_point ? 3 : 2;
    int combinations = 1;
    for (size_t i = 0; i < free.size(); ++i) combinations *= states;
    std::vector<std::pair<int, int>> order;  // (changes, index)
    for (int index = 0; index < combinations; ++index) {
      int changes = 0;
      for (size_t i = 0, rest = size_t(index); i < free.size(); ++i, rest /= size_t(states))
        changes += QuadState(rest % size_t(states)) != free[i].state ? 1 : 0;
      order.emplace_back(changes, index);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [changes, index] : order) {
      Overlay mine = overlay;
      out.changes.clear();
      for (size_t i = 0, rest = size_t(index); i < free.size(); ++i, rest /= size_t(states)) {
        const auto state = QuadState(rest % size_t(states));
        if (state == free[i].state) continue;
        out.changes.push_back({free[i].key, free[i].state, state});
        mine.changes.push_back(out.changes.back());
      }
      if (positive_split(type, global, points, cuts_of(type, global, &mine), point, min_volume,
                         out.split)) {
        out.cell = cell;
        return true;
      }
    }
    return false;
  }

  bool try_pass(uint64_t cell, CellType type, const int32_t* global, const Vec3d* points,
                const std::vector<Quad>& quads, int pass) {
    // Every combination of the quads' possible cuts, cheapest first: fewest face points, then
    // fewest changes that a neighbour must follow, then fewest changes.
    struct Option {
      QuadState state[6];
      int centres = 0, shared = 0, changed = 0, order = 0;
    };
    std::vector<Option> options;
    const int q = static_cast<int>(quads.size());
    int combinations = 1;
    for (int i = 0; i < q; ++i) combinations *= 3;
    for (int index = 0; index < combinations; ++index) {
      Option o;
      o.order = index;
      bool allowed = true;
      for (int i = 0, rest = index; i < q && allowed; ++i, rest /= 3) {
        const auto state = static_cast<QuadState>(rest % 3);
        o.state[i] = state;
        if (state == quads[i].state) continue;
        const bool shared = must_follow(quads[i]);
        allowed = !quads[i].locked && (pass == 3 || state != kCentre) && (pass != 2 || !shared);
        o.centres += state == kCentre ? 1 : 0;
        o.shared += shared ? 1 : 0;
        o.changed += 1;
      }
      if (allowed) options.push_back(o);
    }
    std::sort(options.begin(), options.end(), [](const Option& a, const Option& b) {
      if (a.centres != b.centres) return a.centres < b.centres;
      if (a.shared != b.shared) return a.shared < b.shared;
      if (a.changed != b.changed) return a.changed < b.changed;
      return a.order < b.order;
    });

    const double min_volume = min_split_volume(type, points, volumes_[cell]);
    for (const Option& o : options) {
      Overlay overlay;
      for (int i = 0; i < q; ++i)
        if (o.state[i] != quads[i].state)
          overlay.changes.push_back({quads[i].key, quads[i].state, o.state[i]});
      const FaceCuts cuts = cuts_of(type, global, &overlay);
      CellSplit split;
      if (!positive_split(type, global, points, cuts, pass >= 2, min_volume, split)) continue;
      // Every neighbour across a changed face must still split positively (changing, if it
      // must, its own faces on the block boundary).
      std::vector<Follower> followed;
      bool ok = true;
      for (int i = 0; i < q && ok; ++i) {
        if (o.state[i] == quads[i].state || !must_follow(quads[i])) continue;
        const auto neighbour = static_cast<uint64_t>(quads[i].neighbour);
        bool done = false;
        for (const Follower& f : followed) done |= f.cell == neighbour;
        if (done) continue;
        Follower f;
        ok = follow(neighbour, cell, overlay, pass == 3, f);
        if (ok) {
          for (const Change& c : f.changes) overlay.changes.push_back(c);
          followed.push_back(std::move(f));
        }
      }
      if (!ok) continue;
      commit(cell, overlay.changes, split, followed);
      return true;
    }
    return false;
  }

  void commit(uint64_t cell, const std::vector<Change>& changes, const CellSplit& split,
              const std::vector<Follower>& followed) {
    for (const Change& c : changes) {
      if (c.after == kRule)
        result_.cuts.erase(c.key);
      else
        result_.cuts[c.key] = c.after == kCentre ? QuadCut::centre : QuadCut::other_diagonal;
      if (c.after == kCentre) result_.face_points.emplace_back(c.key, cell);
      if (c.before == kCentre)
        std::erase_if(result_.face_points, [&](const auto& entry) { return entry.first == c.key; });
    }
    result_.splits[cell] = split;
    status_[cell] = Status::repaired;
    if (split.face_points != 0)
      ++result_.face_point_cells;
    else if (split.cell_point)
      ++result_.cell_point;
    else
      ++result_.other_split;
    for (const Follower& f : followed) {
      result_.splits[f.cell] = f.split;
      if (status_[f.cell] == Status::good && followers_.insert(f.cell).second) ++result_.followers;
    }
  }

  const NearBodyBlock& block_;
  const std::vector<double>& volumes_;
  RepairResult& result_;
  PointCells point_cells_;
  std::vector<Status> status_;
  std::unordered_set<uint64_t> followers_;
};

}  // namespace

QuadKey quad_key(const int32_t* global, const int* face_nodes) {
  QuadKey key{global[face_nodes[0]], global[face_nodes[1]], global[face_nodes[2]],
              global[face_nodes[3]]};
  std::sort(key.begin(), key.end());
  return key;
}

FaceCuts repaired_cuts(const RepairResult& repair, CellType type, const int32_t* global) {
  const CellFaces& faces = cell_faces(type);
  FaceCuts cuts;
  for (int f = 0; f < faces.count; ++f) {
    if (faces.size[f] != 4) continue;
    const auto it = repair.cuts.find(quad_key(global, faces.nodes[f]));
    const QuadState state =
        it == repair.cuts.end() ? kRule : (it->second == QuadCut::centre ? kCentre : kOther);
    cuts.cut[f] = to_face_cut(state, global, faces.nodes[f]);
  }
  return cuts;
}

RepairResult repair_warped_cells(const NearBodyBlock& block, const std::vector<uint64_t>& warped,
                                 const std::vector<double>& volumes, uint64_t max_dropped) {
  RepairResult result;
  Repairer repairer(block, volumes, result);
  for (uint64_t cell : warped) repairer.mark_pending(cell);
  // The most constrained first: a cell with fewer free faces chooses before its neighbours
  // fix them (a boundary-layer stack is then repaired from the top, where a pyramid that
  // accepts only one cut of its base sits, down to the wall, where faces are free).
  std::vector<std::pair<int, uint64_t>> order;
  for (uint64_t cell : warped) order.emplace_back(repairer.free_faces(cell), cell);
  std::sort(order.begin(), order.end());
  for (const auto& [free, cell] : order) {
    repairer.repair(cell);
    if (result.dropped > max_dropped) {
      result.gave_up = true;
      break;
    }
  }
  return result;
}

}  // namespace hv
