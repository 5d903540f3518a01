#pragma once
// Parameters of the one-bar planner, grouped by the seed paper's sections. Defaults are the
// paper's values where it gives one (seed paper = Momeni et al., Automation in Construction
// 2022), otherwise ours, with the reason. SI units. Every budget is a count, never a time.

#include <cstdint>

#include "core/planning/rrt_connect.h"

namespace rebarcell::planning {

// Dense interpolation (seed §6.3): the resolution at which every motion is collision-checked
// and the branch-continuity guard of modes 2 and 3.
struct InterpolationParams {
  double max_step_m = 0.005;          // TCP / bar / gantry translation per step (5 mm)
  double max_step_rad = 0.017453292519943295;  // joint or orientation change per step (1°)
  // A step whose arm joints change by more than this (rad, any joint) is a branch switch or a
  // near-singular flip, rejected in modes 2 and 3 (at 1° steps a smooth path moves far less).
  double max_joint_jump_rad = 0.17453292519943295;  // 10°
};

// Rebar path (seed §5.1, eqs. (1)-(2)).
struct RebarPathParams {
  double influence_distance_m = 0.010;  // neighbours within 10 mm push (eq. 1: Δ <= 10 mm)
  double potential_gain = 0.002;        // d(Δ) = gain·Δ·(1/Δ − 1/potential_range)
  double potential_range_m = 0.1;
  double min_step_m = 0.001;            // each push step clamped to [1 mm, 2.5 mm]
  double max_step_m = 0.0025;
  int max_push_steps = 200;             // budget of the potential-field phase
  // The push also ends when the smallest neighbour distance has not grown for this many steps
  // (back at the pose where it was largest); 0: only the stop rule and the budget end it.
  int push_stall_steps = 10;
  // Stop rule (docs/decisions.md): push until every neighbour is at least influence_distance_m
  // away (where the potential vanishes).
  double lift_step_m = 0.01;            // lift waypoints every 10 mm (each one checked)
  double clearance_above_cage_m = 0.05; // lift until the bar's lowest point is this far above
                                        // the highest installed bar point
  double transport_height_m = 0.12;     // bar's lowest point above the cage top while carried
  double above_fixture_m = 0.25;        // lowering into the fixture starts this far above it
  double thread_step_m = 0.05;          // threading: try a lift after every 5 cm along the axis
  double max_thread_m = 3.5;            // threading: give up after this distance
  double transport_step_m = 0.1;        // waypoint spacing of the long transport moves
  double transport_step_rad = 0.15;
};

// Place configurations (seed §5.2).
struct PlaceParams {
  int valid_wanted = 6;            // N valid (robot 0, robot 2) pairs to collect
  int max_samples = 400;           // gantry samples per placing robot, in all
  int ik_per_sample = 8;           // IK solutions tried per gantry sample
  double retreat_m = 0.06;         // gripper linear retreat along -tool z after release
  // U-bars whose tie phase fails with the first place pair sample it again with each placing
  // robot's gantry (x, y) at least this far from every tie (docs/decisions.md, "U-bars
  // (2026-12-14, morning)"); 0 turns the second try off.
  double u_bar_tie_clearance_m = 0.35;
};

// Tie configurations (seed §5.3).
struct TieParams {
  int max_samples = 300;           // gantry + tool-roll samples per tie
  double approach_m = 0.08;        // linear approach of the tying tool along its axis
  // Complete the tie instructions (issue 7.4): when robot 2 cannot reach a tie with the robots
  // the instructions leave holding the bar, a placing robot lets go earlier (never later than
  // instructed, and only after two ties hold the bar) and that tie moves after the release.
  bool derive_releases = true;
  // When the tying robot finds no free path between two ties (or from the last to its safe
  // place), try again through a via state: its arm folded (the waiting arm) with the gantry at
  // the top of its travel, above the start's gantry x, y and then above the goal's, each leg its
  // own free move. On rc1 on its jig the hard moves are from one side of the beam round to the
  // other, past the arm that holds the stirrup; two legs with one narrow end each solve where
  // one RRT with two narrow ends did not (docs/decisions.md, "Tie paths (2026-12-14)").
  bool via_folded = true;
  // Tie configurations near the last (docs/decisions.md, "Tie time (2026-12-14, morning)"): the
  // tie phase collects up to this many valid configurations of each tie (the one the release
  // derivation found, one at the tying robot's present gantry position, random samples) and
  // takes the one it reaches fastest: ranked by the time of a straight joint move from where
  // it stands (TyingMoveEstimate), the first that a direct joint move reaches, else the best
  // through the free-move search. 1: the first found, as before.
  int candidates = 6;
  // Random samples drawn after the first valid configuration of a tie to find the others.
  int extra_samples = 40;
  // The speed override at which candidates are ranked (TimingParams' default).
  double rank_speed_override = 0.5;
  // Random partial shortcuts of every free path of the tying robot that is not one joint move
  // (ShortcutPathPartial; its corners are where the timed path slows down to nearly a stop).
  // 0: only the RRT's own shortcutting.
  int smooth_attempts = 80;
  // When a placing robot released before the next tie (build order) cannot let go and leave
  // past the tying robot standing at the approach of the tie made just before, the tying robot
  // first steps aside to its waiting place (PlannerParams::idle_tying_*), the robot leaves,
  // and then the tying robot goes to the next tie. Tried only after the direct order failed
  // (docs/decisions.md, "rc6 bars (2026-12-14, morning)").
  bool wait_aside_for_returns = true;
};

// Pick-and-place search (seed §5.4).
struct TransportParams {
  int samples_per_waypoint = 6;    // gantry samples tried at each rebar waypoint
  int max_expansions = 600;        // depth-first search nodes in all
  std::int64_t max_collision_checks = 400000;  // collision states the search may examine
  double grasp_approach_m = 0.06;  // pre-grasp above the grips at the fixture
  // After following the grips, each waypoint tries the arms at this fraction of their reach
  // from the next grip (the shoulder on the side it reaches from; 0 turns the candidate off).
  // See docs/decisions.md, "Mat bars".
  double comfortable_reach = 0.75;
  // When the search fails: gantry draws per placing robot for a valid pair of arms holding the
  // bar above the fixture, which a second search steers to (0 turns the second search off).
  // See docs/decisions.md, "Guided transport".
  int guide_samples = 1000;
};

// Everything the one-bar planner needs.
struct PlannerParams {
  InterpolationParams interpolation;
  RebarPathParams rebar_path;
  PlaceParams place;
  TieParams tie;
  TransportParams transport;
  RrtParams rrt;
  // RRT-Connect of the tying robot (the paths between ties, and to and from them). Its budget is
  // 8000 iterations, not 4000: with joint 6 free (below), 42 tie-path RRT calls on rc1 on its
  // jig that were given 20 000 needed at most 5 666, four of them more than 3 000 (the tail
  // that failed at 4 000). A larger budget changes no path found within the smaller one.
  RrtParams tying_rrt{8000, 0.5, 60};
  // Joint 6 turns the tying tool about its own axis. The tool is a capsule on that axis and the
  // flange (link_6) a sphere on it, so J6 changes no collision; the RRT samples J6 only between
  // its start and goal values instead of over ±360° (uniform J6 samples made most of every
  // extension a turn of the tool about itself). Every state and motion is still checked: for a
  // tool that is not symmetric this only narrows the search.
  bool tying_rrt_free_j6 = true;
  // Gantry y of the tying robot while it waits (x at the midpoint of the outer robots, z and
  // arm at the cell's safe position): the far side of the table, out of the corridor the bars
  // travel through between the cage and the fixture (the cell's safe y, 2.7 m, lies in it).
  double idle_tying_gantry_y_m = 0.3;
  // Joint 1 of the tying robot while it waits (rad; the rest of the arm is the cell's safe
  // arm). The safe arm folded at J1 = 0 leans along the gantry x axis, 0.31 m towards robot 1
  // (link_2) and 0.43 m towards robot 3 (forearm); turned to +90° it leans across the rails,
  // out over the outside of the cell, and stays within 0.14 m of its own gantry in x. Placing
  // robots straddling a transverse bar or a U-bar stand only two separations (0.8 m) apart,
  // and at J1 = 0 the waiting robot hit their bases.
  double idle_tying_arm_j1_rad = 1.5707963267948966;
  // Workspace sampling of gantry positions (seed §6.2): r = reach·Beta(1.5, 2.5), φ triangular.
  double beta_alpha = 1.5;
  double beta_beta = 2.5;
};

}  // namespace rebarcell::planning
