// bulgekit/editing.h: changing a catalogue, one checked edit at a time.
//
// Pure functions on a Catalogue value: no files, no scenes, no locks. The CLI
// (`bulge add`, `rename`, `recode`, `section`, `keypoint`, `rm`) calls them, and
// the browser server (src/server.cpp) those of creating, updating, renaming,
// recoding and deleting a bulge (appendDefinition, replaceDefinition,
// renameDefinition, recodeDefinition, removeDefinition), both inside
// editCatalogue() (bulgekit/project.h), which adds the lock and the safe save,
// or, for a recode that rewrites scenes too, inside editProject()
// (bulgekit/journal.h). Every edit is checked by the rules of
// bulgekit/catalogue.h, the same the reader applies, and is all or nothing: an
// edit that would break a rule leaves the catalogue exactly as it was and says
// which rule. Skipped definitions (Catalogue::skipped) keep their place among
// the definitions when definitions are added or removed, and their codes are
// reserved. An edited definition keeps its Definition::source, so that a save
// (writeEditedCatalogue(), bulgekit/format.h) rewrites it in its place and
// nothing else. docs/editing.md describes the commands built on these functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"

namespace bulgekit {

// What an edit did. On failure the catalogue is unchanged and the error in
// `diagnostics` is the rule broken (the message of the check* function of
// catalogue.h when a rule of the format was broken, prefixed with what was
// being edited). A warning there says the edit was made, but e.g. the name is
// not unique.
struct EditReport {
  std::vector<Diagnostic> diagnostics;
  std::int32_t code = 0;  // the definition edited (for an add: its new code)
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// The flat shape of a new definition: one section at angle 0 with the
// keypoints `0 0 0` and `1 1 0` (no bulge at all until it is edited).
[[nodiscard]] std::vector<Section> flatSections();

// Appends a definition named `name` at the end of the catalogue (after any
// skipped text that ends the file). Its sections are copied from the
// definition with code `like`, or are flatSections(). Its code is `code`, or
// nextFreeCode(catalogue, reserved) (bulgekit/catalogue.h) when none is given,
// which never hands out the code of a skipped definition. Refuses a bad name,
// a code out of range, in use or held by a skipped definition, and an unknown
// `like`. A name that another definition already has is allowed, with a warning.
[[nodiscard]] EditReport addDefinition(Catalogue& catalogue, std::string_view name,
                                       std::optional<std::int64_t> code = std::nullopt,
                                       std::optional<std::int32_t> like = std::nullopt,
                                       std::span<const std::int32_t> reserved = {});

// The same for a whole definition (what the browser's New and Duplicate
// send): appended with the code `code`, or nextFreeCode(catalogue, reserved)
// when none is given (definition.code is then ignored), by the rules of
// addDefinition. The definition goes in as new: written in canonical form.
[[nodiscard]] EditReport appendDefinition(Catalogue& catalogue, Definition definition,
                                          std::optional<std::int64_t> code = std::nullopt,
                                          std::span<const std::int32_t> reserved = {});

// Inserts `definition` at `index` (clamped to the end) as it is (but as new to
// the file: without a Definition::source, written in canonical form), keeping every
// skipped text before the same definition it stood before. Refuses a
// definition that breaks a rule or whose code is in use, by a definition or
// by a skipped one.
[[nodiscard]] EditReport insertDefinition(Catalogue& catalogue, std::size_t index,
                                          Definition definition);

// Gives definition `code` the name `name`. A name another definition has is
// allowed, with a warning.
[[nodiscard]] EditReport renameDefinition(Catalogue& catalogue, std::int32_t code,
                                          std::string_view name);

// Gives definition `code` the code `new_code` (in place, keeping its position).
// Refuses a code out of range or used by another definition, and the code of
// a skipped definition (naming it and its line); recoding to the
// same code succeeds and changes nothing. Scenes are not touched here
// (see recodeReferences in bulgekit/references.h).
[[nodiscard]] EditReport recodeDefinition(Catalogue& catalogue, std::int32_t code,
                                          std::int64_t new_code);

// Replaces definition `code` with `definition` (name, code and sections), in
// place: what the browser's Section editor sends back. The new code may
// differ, but not clash with another definition or a skipped one. A name
// another definition has is allowed, with a warning.
[[nodiscard]] EditReport replaceDefinition(Catalogue& catalogue, std::int32_t code,
                                           Definition definition);

// Sets the section of definition `code` at `angle` to `keypoints`: replaces
// the section at that angle, or adds one, placed before the first section of
// a greater angle so that sections in angle order stay in order. Refuses an
// angle out of 0..360, 360 where 0 is (or 0 where 360 is), fewer than two
// keypoints, a p outside [0, 1] or decreasing, a number that is not finite.
[[nodiscard]] EditReport setSection(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                                    std::vector<Keypoint> keypoints);

// Removes the section at `angle` of definition `code`. Refuses to remove a
// definition's last section (a bulge needs at least one).
[[nodiscard]] EditReport removeSection(Catalogue& catalogue, std::int32_t code, std::int64_t angle);

// Keypoint edits in the section at `angle` of definition `code`. `index`
// counts from 0 (the keypoint nearest the joint). setKeypoint replaces the
// keypoint at `index`; addKeypoint inserts one at `index`, or, when no index is
// given, after the last keypoint whose p is not greater than the new one's (so
// p stays in order); removeKeypoint refuses to leave fewer than two keypoints.
// Each refuses a result that breaks the rules of a section.
[[nodiscard]] EditReport setKeypoint(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                                     std::size_t index, Keypoint keypoint);
[[nodiscard]] EditReport addKeypoint(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                                     Keypoint keypoint,
                                     std::optional<std::size_t> index = std::nullopt);
[[nodiscard]] EditReport removeKeypoint(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                                        std::size_t index);

// Removes definition `code`. Skipped texts that stood after it keep their place.
[[nodiscard]] EditReport removeDefinition(Catalogue& catalogue, std::int32_t code);

struct KeypointParse {
  std::vector<Keypoint> keypoints;      // empty on error
  std::vector<Diagnostic> diagnostics;  // the error: names the item at fault (1-based) and why
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Parses keypoints written `p x y; p x y; ...`: items separated by `;`, each
// exactly three numbers separated by spaces or tabs, as the bulge_types
// reader spells numbers (decimal, finite: `1`, `.5`, `-0.25`, `1e-3`). Empty
// items (a trailing `;`) are ignored; no item at all is an error. Only the
// spelling is checked here: p's range and order are the section's rules,
// checked by the edit.
[[nodiscard]] KeypointParse parseKeypoints(std::string_view text);

// One keypoint `p x y`, with the errors of parseKeypoints (without an item number).
[[nodiscard]] KeypointParse parseKeypoint(std::string_view text);

}  // namespace bulgekit
