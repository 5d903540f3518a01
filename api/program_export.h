#pragma once
// The programs of an approved plan: generated from the stored plan document at approval, in the
// three formats the cell needs (docs/api.md "Programs"):
//   json  — program JSON for the cell PC (core/formats/program_json.h), served as it is;
//   rapid — the ABB RAPID MultiMove modules (core/formats/rapid.h) as one JSON bundle
//           {"format":"rebarcell.rapid-bundle","version":1,"files":[{"task","file_name","text"}]};
//   bvbs  — BVBS records for the cut-and-bend machine (core/formats/bvbs.h), one per bar in the
//           plan's order, CRLF-terminated.
// The same refusals as `rebarcell export`: a plan that does not read, is not verified, has a bar
// that did not plan, or was made for another cell or cage than the ones given (their
// fnv1a64 file hashes) produces no program at all.

#include <string>
#include <vector>

#include "api/problem_json.h"
#include "storage/types.h"

namespace rebarcell::api {

// Either all three programs (problems empty) or none and every reason (problems non-empty,
// pointers like "/programs/rapid" or into the plan document "/bars/3/...").
struct ProgramExport {
  std::vector<storage::NewProgram> programs;
  std::vector<FieldProblem> problems;
};

// Builds the json, rapid and bvbs programs of a plan. `plan_document` is the stored plan JSON,
// `cage_document` the cage JSON of the plan's cage version, `cell_document` the cell JSON the
// server runs with. Never throws. Thread-safe (pure function of its arguments).
ProgramExport ExportPrograms(const std::string& plan_document, const std::string& cage_document,
                             const std::string& cell_document);

}  // namespace rebarcell::api
