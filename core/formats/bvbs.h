#pragma once
// BVBS (.abs) writer: one record per bar for bending and cutting machines
// (docs/formats/bvbs.md, notes rebar-formats.md §2). Lengths in the file are millimetres.

#include <string>
#include <string_view>

#include "core/model/cage.h"

namespace rebarcell::formats {

// Header values shared by every record of a file. Each must be printable ASCII without '@'
// (WriteBvbs throws std::invalid_argument naming the field otherwise). Value type.
struct BvbsOptions {
  std::string project;  // header `j`
  std::string plan;     // header `r` (drawing number)
  std::string index;    // header `i` (drawing index / revision)
};

// The BVBS checksum of a record prefix that runs from the first character of the record up to
// and including the `C` of its `@C` block: 96 - (sum of the ASCII codes) mod 32, in 65...96.
// Thread-safe: a pure function.
int BvbsChecksum(std::string_view record_up_to_and_including_C);

// Writes the cage as BVBS records, CRLF-terminated, one per bar in installation order
// (cage.supplementary->installation_order when present; bars it does not list follow in bar
// order), else in bar order. Planar bars are BF2D (outside-dimension legs with signed bend
// angles, last leg w0); non-planar bars (helices included) are BF3D (outside-dimension leg
// vectors in the bar's own frame). BFWE is never written. Header: j r i p l n e d g s v with
// p = the bar mark (or its id), l = sum of the legs (mm), n = 1, e = mass of one piece (kg, 3
// decimals), s = model::MinMandrelDiameterM (mm). Throws std::invalid_argument naming the bar
// and field for a bar without geometry, a non-positive diameter, text fields with '@' or
// non-printable characters, or an installation order naming an unknown or repeated bar.
// Thread-safe: a pure function of its arguments.
std::string WriteBvbs(const model::Cage& cage, const BvbsOptions& options);

}  // namespace rebarcell::formats
