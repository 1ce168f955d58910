// A catalogue as a person writes one, for the tests of edits that keep bytes
// (docs/format.md, "Edits keep bytes"): CRLF line ends, numbers spelled `0`,
// `.5`, `1e-1`, extra blank lines, a double space, and a skipped definition
// in the middle that holds code 12, the code after every other. Each part is
// spelled out so that a test writes its expected file by hand, part by part.
#pragma once

#include <string>

namespace bulgekit::testing::hand_made {

// Lines 1-5.
inline const std::string kA = "bulge: \"A\" code: 1\r\nangle: 0\r\n0 0 0\r\n.5 .5 1e-1\r\n1 1 0";
// Ends line 5; lines 6 and 7 are blank.
inline const std::string kGapA = "\r\n\r\n\r\n";
// Lines 8-11.
inline const std::string kB = "bulge: \"B\" code: 2\r\nangle: 0\r\n0 0 0\r\n1 1 .25";
// Ends line 11; line 12 is blank.
inline const std::string kGapB = "\r\n\r\n";
// Lines 13-16: skipped, angle 400 is out of range; its code 12 is read.
inline const std::string kBroken = "bulge: \"Broken\" code: 12\r\nangle: 400\r\n0 0 0\r\n1 1 0";
// Ends line 16; lines 17-19 are blank.
inline const std::string kGapBroken = "\r\n\r\n\r\n\r\n";
// Lines 20-26.
inline const std::string kC =
    "bulge: \"C\" code: 3\r\nangle: 0\r\n0  0 0\r\n1 1 0\r\nangle: 90\r\n0 0 0\r\n1 1 1e-1";
inline const std::string kEnd = "\r\n";

inline std::string file() {
  return kA + kGapA + kB + kGapB + kBroken + kGapBroken + kC + kEnd;
}

// What the writer spells, written out by hand with the file's CRLF.
inline const std::string kFlatD =
    "bulge: \"D\" code: 13\r\nangle: 0\r\n0.000000 0.000000 0.000000\r\n"
    "1.000000 1.000000 0.000000";

}  // namespace bulgekit::testing::hand_made
