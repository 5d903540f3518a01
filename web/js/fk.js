// Forward kinematics of the cell, in plain JavaScript (no three.js), mirroring the C++
// CellModel (core/kinematics/cell_model.h) so the dashboard poses the robots exactly as the
// planner does. Input: a cell description in the cells/default.json format (docs/formats/
// cell-json.md) and a 27-vector in CellModel joint order (robot 1: gantry x, y, z in metres,
// J1..J6 in radians; then robot 2; then robot 3). Poses are 4x4 row-major arrays (16 numbers).
// Tested against the C++ FK on shared vectors (web/tests/unit/fk.test.mjs).

export const FRAMES = ['bridge', 'gantry', 'base', 'link_1', 'link_2', 'link_3', 'link_4',
  'link_5', 'link_6', 'tool0', 'tcp'];
export const DOF_PER_ROBOT = 9;

const DEG = Math.PI / 180;

export function identity() {
  return [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
}

export function multiply(a, b) {
  const out = new Array(16);
  for (let r = 0; r < 4; r++) {
    for (let c = 0; c < 4; c++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[r * 4 + k] * b[k * 4 + c];
      out[r * 4 + c] = s;
    }
  }
  return out;
}

export function translation(x, y, z) {
  return [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1];
}

// Rotation of `angle` radians about the unit axis (ax, ay, az) (Rodrigues).
export function axisAngle(ax, ay, az, angle) {
  const n = Math.hypot(ax, ay, az);
  const x = ax / n, y = ay / n, z = az / n;
  const c = Math.cos(angle), s = Math.sin(angle), t = 1 - c;
  return [
    t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0,
    t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0,
    t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0,
    0, 0, 0, 1,
  ];
}

// URDF rpy: R = Rz(yaw) * Ry(pitch) * Rx(roll), angles in degrees here (cell JSON "rpy_deg").
export function rpyDeg(rpy) {
  const [r, p, y] = rpy.map((v) => v * DEG);
  return multiply(axisAngle(0, 0, 1, y), multiply(axisAngle(0, 1, 0, p), axisAngle(1, 0, 0, r)));
}

// A cell JSON pose {"xyz_m": [...], "rpy_deg": [...]} as a matrix.
export function pose(p) {
  const [x, y, z] = p?.xyz_m ?? [0, 0, 0];
  return multiply(translation(x, y, z), rpyDeg(p?.rpy_deg ?? [0, 0, 0]));
}

export function applyPoint(X, p) {
  return [
    X[0] * p[0] + X[1] * p[1] + X[2] * p[2] + X[3],
    X[4] * p[0] + X[5] * p[1] + X[6] * p[2] + X[7],
    X[8] * p[0] + X[9] * p[1] + X[10] * p[2] + X[11],
  ];
}

// Precomputes what FK needs from a cell description. Returns an object for robotFrames().
export function prepareCell(cell) {
  const robots = cell.robots.map((r) => {
    const arm = cell.arms[r.arm];
    const tool = cell.tools[r.tool];
    return {
      name: r.name,
      role: r.role,
      joints: arm.joints.map((j) => ({ origin: pose(j.origin), axis: j.axis })),
      link6ToTool0: pose(arm.link_6_to_tool0),
      tool0ToTcp: pose(tool.tcp),
      // A robot may have its own mount (robot 3 faces robot 1); else the gantry's.
      gantryToBase: pose(r.gantry_to_base ?? cell.gantry.gantry_to_base),
      arm,
      tool,
    };
  });
  return { cell, robots };
}

// Every frame of robot `r` (0-based) in the Cell frame, from its 9 joints `q9`.
// Returns an object keyed by FRAMES names.
export function robotFrames(prepared, r, q9) {
  const R = prepared.robots[r];
  const out = {};
  out.bridge = translation(q9[0], 0, 0);
  out.gantry = translation(q9[0], q9[1], q9[2]);
  out.base = multiply(out.gantry, R.gantryToBase);
  let X = out.base;
  for (let i = 0; i < 6; i++) {
    const j = R.joints[i];
    X = multiply(X, multiply(j.origin, axisAngle(j.axis[0], j.axis[1], j.axis[2], q9[3 + i])));
    out[`link_${i + 1}`] = X;
  }
  out.tool0 = multiply(out.link_6, R.link6ToTool0);
  out.tcp = multiply(out.tool0, R.tool0ToTcp);
  return out;
}

// Frames of all three robots from a 27-vector.
export function cellFrames(prepared, q27) {
  return prepared.robots.map((_, r) =>
    robotFrames(prepared, r, q27.slice(r * DOF_PER_ROBOT, (r + 1) * DOF_PER_ROBOT)));
}

// The home state (27-vector) from the description.
export function homeState(cell) {
  const q = [];
  for (const r of cell.robots) {
    q.push(...r.home.gantry_xyz_m, ...r.home.arm_deg.map((v) => v * DEG));
  }
  return q;
}
