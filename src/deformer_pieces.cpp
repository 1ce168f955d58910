// The bound fields' stores and the pieces a frame is cut into
// (docs/deformer.md, "Data layout"): each field kept only over the ranges of
// internal order it moves, and pieces over which the set of fields is one.
#include <algorithm>
#include <cstring>
#include <utility>

#include "deformer_bind.h"

namespace bulgekit::detail {

namespace {

// Internal pieces are at most this long, so that a frame splits into enough
// parts for the threads to share.
constexpr std::uint32_t kPieceLength = kMaxPieceLength;
// A run of the original order shorter than this is not worth a piece of its
// own (each costs a call and a tail); such runs are gathered into scattered
// pieces, whose outputs go through the order array.
constexpr std::uint32_t kMinRun = 64;
// Inside one field, a run of this many untouched vertices ends a range: up to
// it, storing zeros is cheaper than another piece.
constexpr std::uint32_t kRangeGap = 32;

}  // namespace

std::vector<FieldRange> flaggedRanges(const Buffer<std::uint32_t>& order,
                                      const std::uint8_t* flag) {
  std::vector<FieldRange> ranges;
  const auto n = static_cast<std::uint32_t>(order.size());
  std::size_t offset = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!flag[order[i]]) continue;
    if (!ranges.empty() && i - ranges.back().end < kRangeGap) {
      offset += i + 1 - ranges.back().end;
      ranges.back().end = i + 1;
    } else {
      ranges.push_back({i, i + 1, offset});
      offset += 1;
    }
  }
  return ranges;
}

void buildPieces(BoundData& data) {
  const auto n = static_cast<std::uint32_t>(data.vertex_count);
  struct Span {
    std::uint32_t field;
    const FieldRange* range;
  };
  std::vector<Span> spans;
  std::vector<std::uint32_t> cuts = {0, n};
  for (std::size_t f = 0; f < data.fields.size(); ++f) {
    for (const FieldRange& range : data.fields[f].ranges) {
      spans.push_back({static_cast<std::uint32_t>(f), &range});
      cuts.push_back(range.begin);
      cuts.push_back(range.end);
    }
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  std::stable_sort(spans.begin(), spans.end(),
                   [](const Span& a, const Span& b) { return a.range->begin < b.range->begin; });

  std::vector<Span> active;
  std::size_t next_span = 0;
  for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
    const std::uint32_t begin = cuts[c];
    const std::uint32_t end = cuts[c + 1];
    std::erase_if(active, [&](const Span& span) { return span.range->end <= begin; });
    while (next_span < spans.size() && spans[next_span].range->begin <= begin) {
      active.push_back(spans[next_span++]);
    }
    // Fields are added in field order in every piece, so every kernel and
    // thread count rounds the same way.
    std::sort(active.begin(), active.end(),
              [](const Span& a, const Span& b) { return a.field < b.field; });
    // Long runs of consecutive original indices become pieces of their own;
    // short ones are gathered into scattered pieces.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> runs;  // [begin, end)
    for (std::uint32_t at = begin; at < end;) {
      std::uint32_t stop = at + 1;
      while (stop < end && data.order[stop] == data.order[stop - 1] + 1) ++stop;
      runs.emplace_back(at, stop);
      at = stop;
    }
    std::vector<std::pair<std::uint32_t, bool>> splits;  // piece begin, scattered
    for (std::size_t r = 0; r < runs.size();) {
      const auto [run_begin, run_end] = runs[r];
      if (run_end - run_begin >= kMinRun) {
        for (std::uint32_t at = run_begin; at < run_end; at += kPieceLength) {
          splits.emplace_back(at, false);
        }
        ++r;
        continue;
      }
      std::size_t last = r;
      while (last + 1 < runs.size() && runs[last + 1].second - runs[last + 1].first < kMinRun &&
             runs[last + 1].second - run_begin <= kPieceLength) {
        ++last;
      }
      splits.emplace_back(run_begin, true);
      r = last + 1;
    }
    for (std::size_t k = 0; k < splits.size(); ++k) {
      const std::uint32_t at = splits[k].first;
      Piece piece;
      piece.begin = at;
      piece.end = k + 1 < splits.size() ? splits[k + 1].first : end;
      piece.scattered = splits[k].second ? 1 : 0;
      piece.out_begin = data.order[at];
      piece.refs_begin = static_cast<std::uint32_t>(data.refs.size());
      for (const Span& span : active) {
        const FieldStore& store = data.fields[span.field];
        const std::size_t vertex = span.range->offset + (at - span.range->begin);
        FieldRef ref;
        ref.field = span.field;
        ref.compact = store.compact ? 1 : 0;
        ref.positions = store.positions.data() + store.stride() * vertex;
        ref.normals = store.normals.data() + 3 * vertex;
        std::copy_n(store.origin, 3, ref.origin);
        std::copy_n(store.axis, 3, ref.axis);
        data.refs.push_back(ref);
      }
      piece.refs_count = static_cast<std::uint32_t>(data.refs.size() - piece.refs_begin);
      data.pieces.push_back(piece);
    }
  }
}

void storeField(const Buffer<std::uint32_t>& order, std::vector<FieldRange> ranges,
                const float* positions, const float* normals, const std::uint8_t* state,
                const SkinnedMeshView& mesh, const BulgeField& field, ThreadPool* pool,
                FieldStore& store) {
  std::size_t vertices = 0;
  for (const FieldRange& range : ranges) vertices += range.end - range.begin;
  const std::size_t stride = store.stride();
  store.positions = Buffer<float>(stride * vertices + kPadFloats);
  store.normals = Buffer<float>(3 * vertices + kPadFloats);
  std::fill_n(store.positions.data() + stride * vertices, kPadFloats, 0.0f);
  std::fill_n(store.normals.data() + 3 * vertices, kPadFloats, 0.0f);
  for (int c = 0; c < 3; ++c) {
    store.origin[c] = static_cast<float>(field.origin[static_cast<std::size_t>(c)]);
    store.axis[c] = static_cast<float>(field.axis[static_cast<std::size_t>(c)]);
  }
  // Hand the copy out in pieces of at most 16k vertices.
  struct Part {
    const FieldRange* range;
    std::uint32_t begin;
    std::uint32_t end;
  };
  std::vector<Part> parts;
  for (const FieldRange& range : ranges) {
    for (std::uint32_t at = range.begin; at < range.end; at += 16384) {
      parts.push_back({&range, at, std::min(range.end, at + 16384)});
    }
  }
  forChunks(pool, parts.size(), 1, [&](std::size_t first, std::size_t last) {
    for (std::size_t p = first; p < last; ++p) {
      const Part& part = parts[p];
      std::size_t vertex = part.range->offset + (part.begin - part.range->begin);
      for (std::uint32_t i = part.begin; i < part.end; ++i, ++vertex) {
        const std::uint8_t flags = state[order[i]];
        const std::size_t from = 3 * std::size_t{order[i]};
        if (flags & kTurns) {
          std::memcpy(&store.normals[3 * vertex], normals + from, 3 * sizeof(float));
        } else {
          std::fill_n(&store.normals[3 * vertex], 3, 0.0f);
        }
        if (!store.compact) {
          if (flags & kMoves) {
            std::memcpy(&store.positions[3 * vertex], positions + from, 3 * sizeof(float));
          } else {
            std::fill_n(&store.positions[3 * vertex], 3, 0.0f);
          }
          continue;
        }
        const Vec3 delta = flags & kMoves ? load3(positions + from) : Vec3{};
        const double along = dot(delta, field.axis);
        const Vec3 e = sub(load3(&mesh.positions[from]), field.origin);
        const double t = dot(e, field.axis);
        const Vec3 d = sub(e, scale(field.axis, t));
        const double rho2 = dot(d, d);
        const double beta = rho2 > 0 ? dot(sub(delta, scale(field.axis, along)), d) / rho2 : 0.0;
        store.positions[2 * vertex] = static_cast<float>(beta);
        store.positions[2 * vertex + 1] = static_cast<float>(along - beta * t);
      }
    }
  });
  store.ranges = std::move(ranges);
}

}  // namespace bulgekit::detail
