// writeEditedCatalogue(): a save that rewrites only what an edit changed
// (bulgekit/format.h, docs/format.md "Edits keep bytes").
#include <cmath>
#include <cstring>
#include <set>

#include "bulgekit/format.h"

namespace bulgekit {

namespace {

constexpr std::string_view kBom = "\xEF\xBB\xBF";

bool isBlank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

bool sameBits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

// Equal to the last bit: a keypoint edited from 0 to -0 is a change, though 0 == -0.
bool sameDefinition(const Definition& a, const Definition& b) {
  if (a.name != b.name || a.code != b.code || a.sections.size() != b.sections.size()) return false;
  for (std::size_t s = 0; s < a.sections.size(); ++s) {
    const Section& x = a.sections[s];
    const Section& y = b.sections[s];
    if (x.angle != y.angle || x.keypoints.size() != y.keypoints.size()) return false;
    for (std::size_t k = 0; k < x.keypoints.size(); ++k) {
      const Keypoint& p = x.keypoints[k];
      const Keypoint& q = y.keypoints[k];
      if (!sameBits(p.p, q.p) || !sameBits(p.x, q.x) || !sameBits(p.y, q.y)) return false;
    }
  }
  return true;
}

// One definition or skipped text of the catalogue, in the order they are written.
struct Piece {
  std::optional<SourceSpan> place;  // where it stood: its separator is the one before that place
  bool keep = false;                // its bytes at `place` are still what it is
  std::string text;                 // when not kept: what is written, without a final line break
};

class Splicer {
 public:
  explicit Splicer(const Catalogue& catalogue) : catalogue_(catalogue), source_(*catalogue.source) {
    if (source_.substr(0, kBom.size()) == kBom) start_ = kBom.size();
    const std::size_t lf = source_.find('\n');
    if (lf != std::string_view::npos && lf > 0 && source_[lf - 1] == '\r') eol_ = "\r\n";
  }

  std::string run() {
    std::vector<Piece> pieces;
    std::size_t next_skipped = 0;
    auto flushSkipped = [&](std::size_t up_to) {
      for (; next_skipped < catalogue_.skipped.size() &&
             catalogue_.skipped[next_skipped].before <= up_to;
           ++next_skipped) {
        pieces.push_back(skippedPiece(catalogue_.skipped[next_skipped]));
      }
    };
    for (std::size_t i = 0; i < catalogue_.definitions.size(); ++i) {
      flushSkipped(i);
      pieces.push_back(definitionPiece(catalogue_.definitions[i]));
    }
    flushSkipped(static_cast<std::size_t>(-1));

    std::size_t first_text = start_;
    while (first_text < source_.size() && isBlank(source_[first_text])) ++first_text;
    std::string out(source_.substr(0, start_));
    if (pieces.empty()) {
      // A file of blanks stays as it is; one whose every definition was removed is emptied.
      return first_text == source_.size() ? std::string(source_) : out;
    }
    std::size_t last_text = source_.size();
    while (last_text > first_text && isBlank(source_[last_text - 1])) --last_text;
    // The file's leading blank lines stay at its start, whichever piece comes first.
    out += source_.substr(start_, first_text - start_);
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      const Piece& piece = pieces[i];
      if (i > 0) {
        if (piece.place) {
          out += separatorBefore(piece.place->offset);
        } else {
          out += eol_;
          out += eol_;
        }
      }
      if (piece.keep) {
        out += source_.substr(piece.place->offset, piece.place->size);
      } else {
        out += piece.text;
      }
    }
    const std::string_view tail = source_.substr(last_text);
    out += tail;
    if (!pieces.back().keep && tail.find('\n') == std::string_view::npos) out += eol_;
    return out;
  }

 private:
  // A span that lies in the source and that no earlier piece took.
  bool claim(const std::optional<SourceSpan>& span) {
    if (!span || span->offset < start_ || span->offset > source_.size() ||
        span->size > source_.size() - span->offset) {
      return false;
    }
    return claimed_.insert(span->offset).second;
  }

  Piece skippedPiece(const SkippedText& skipped) {
    Piece piece;
    if (claim(skipped.source)) {
      piece.place = skipped.source;
      piece.keep = source_.substr(skipped.source->offset, skipped.source->size) == skipped.text;
    }
    if (!piece.keep) piece.text = skipped.text;
    return piece;
  }

  Piece definitionPiece(const Definition& definition) {
    Piece piece;
    if (claim(definition.source)) {
      piece.place = definition.source;
      const ReadResult alone =
          readCatalogue(source_.substr(definition.source->offset, definition.source->size));
      piece.keep = alone.catalogue.skipped.empty() && alone.catalogue.definitions.size() == 1 &&
                   sameDefinition(alone.catalogue.definitions.front(), definition);
    }
    if (!piece.keep) {
      std::string text = writeDefinition(definition);
      text.pop_back();  // the separator that follows brings the line break
      piece.text = withEol(text);
    }
    return piece;
  }

  // The blanks and line breaks that stood before `offset` in the source.
  std::string_view separatorBefore(std::size_t offset) const {
    std::size_t from = offset;
    while (from > start_ && isBlank(source_[from - 1])) --from;
    if (from == offset) return " ";  // cannot happen for a span the reader made; keeps tokens apart
    return source_.substr(from, offset - from);
  }

  std::string withEol(std::string_view text) const {
    if (eol_ == "\n") return std::string(text);
    std::string out;
    out.reserve(text.size() + text.size() / 16);
    for (char c : text) {
      if (c == '\n' && (out.empty() || out.back() != '\r')) out += '\r';
      out += c;
    }
    return out;
  }

  const Catalogue& catalogue_;
  std::string_view source_;
  std::size_t start_ = 0;  // after a BOM
  std::string_view eol_ = "\n";
  std::set<std::size_t> claimed_;
};

// Read back, the spliced text must give the catalogue that was spliced.
bool readsAs(std::string_view text, const Catalogue& catalogue) {
  const ReadResult back = readCatalogue(text);
  if (back.catalogue.definitions != catalogue.definitions) return false;
  if (back.catalogue.skipped.size() != catalogue.skipped.size()) return false;
  for (std::size_t i = 0; i < catalogue.skipped.size(); ++i) {
    const SkippedText& a = back.catalogue.skipped[i];
    const SkippedText& b = catalogue.skipped[i];
    if (a.text != b.text || a.before != b.before) return false;
  }
  return true;
}

}  // namespace

std::string writeEditedCatalogue(const Catalogue& catalogue) {
  if (!catalogue.source) return writeCatalogue(catalogue);
  std::string spliced = Splicer(catalogue).run();
  if (!readsAs(spliced, catalogue)) return writeCatalogue(catalogue);
  return spliced;
}

}  // namespace bulgekit
