#pragma once
// Shared set-up of the sequencing tests: the default cell and reference cages placed in it, with
// their supplementary data stripped, built once per test binary.
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "core/formats/cell_json.h"
#include "core/model/reference_cages.h"
#include "core/planning/planning_scene.h"

namespace rebarcell::sequencing::testing {

inline std::shared_ptr<const kinematics::CellModel> DefaultCell() {
  static const std::shared_ptr<const kinematics::CellModel> cell =
      std::make_shared<const kinematics::CellModel>(
          formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json"));
  return cell;
}

// Reference cage `name` ("rc1" ... "rc6"), `variant` ("" or "helix"), in the default cell;
// `strip` removes the supplementary data the generator gives it.
inline const planning::PlanningScene& Scene(const std::string& name, const std::string& variant = "",
                                            bool strip = true) {
  static std::mutex mu;
  static std::map<std::string, std::unique_ptr<planning::PlanningScene>> scenes;
  std::lock_guard<std::mutex> lock(mu);
  auto& s = scenes[name + "/" + variant + (strip ? "/stripped" : "/full")];
  if (!s) {
    model::Cage cage = model::GenerateReferenceCage(name, variant);
    if (strip) cage.supplementary.reset();
    s = std::make_unique<planning::PlanningScene>(planning::MakePlanningScene(DefaultCell(), std::move(cage)));
  }
  return *s;
}

// Reference cage `name` ("rc1", "rc2", "rc3") on its jig (variant "jig") in cells/beam-jig.json,
// the cell it is planned in, with its supplementary data stripped.
inline const planning::PlanningScene& JigScene(const std::string& name) {
  static std::mutex mu;
  static std::map<std::string, std::unique_ptr<planning::PlanningScene>> scenes;
  static const std::shared_ptr<const kinematics::CellModel> cell = std::make_shared<const kinematics::CellModel>(
      formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/beam-jig.json"));
  std::lock_guard<std::mutex> lock(mu);
  auto& s = scenes[name];
  if (!s) {
    model::Cage cage = model::GenerateReferenceCage(name, "jig");
    cage.supplementary.reset();
    s = std::make_unique<planning::PlanningScene>(planning::MakePlanningScene(cell, std::move(cage)));
  }
  return *s;
}

}  // namespace rebarcell::sequencing::testing
