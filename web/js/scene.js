// The 3D view: the cell (table, fixture, rails, gantries, arms drawn from the same capsule model
// the planner uses, posed by js/fk.js) and the cage (bars as swept tubes, one merged mesh per
// group so that rc6's 224 bars stay one draw call each; colours per bar for status).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { prepareCell, robotFrames, DOF_PER_ROBOT, pose as cellPose, multiply } from './fk.js';

export const GROUP_COLORS = ['#3b82f6', '#f59e0b', '#10b981', '#a855f7', '#ef4444', '#14b8a6',
  '#eab308', '#6366f1'];
export const STATUS_COLORS = {
  planned: null, approved: null, // keep the group colour
  pending: '#4b5563',             // while the cage is planned: not finished yet
  requested: '#a3e635', picked: '#facc15', placed: '#fb923c', tying: '#f472b6', tied: '#22c55e', failed: '#dc2626',
  selected: '#ffffff',
};
const BACKGROUND = 0x1b1f27;
export const GHOST_COLOR = '#cbd5e1';

function matrixFromRowMajor(X) {
  const m = new THREE.Matrix4();
  m.set(...X);
  return m;
}

// A pose {xyz_m, quat_wxyz} as a THREE.Matrix4.
export function matrixFromPose(p) {
  const [w, x, y, z] = p.quat_wxyz;
  const m = new THREE.Matrix4();
  m.compose(new THREE.Vector3(...p.xyz_m), new THREE.Quaternion(x, y, z, w), new THREE.Vector3(1, 1, 1));
  return m;
}

function capsuleMesh(c, material) {
  const p0 = new THREE.Vector3(...c.p0_m);
  const p1 = new THREE.Vector3(...c.p1_m);
  const len = p0.distanceTo(p1);
  const geom = len < 1e-6
    ? new THREE.SphereGeometry(c.radius_m, 16, 12)
    : new THREE.CapsuleGeometry(c.radius_m, len, 6, 16);
  const mesh = new THREE.Mesh(geom, material);
  const mid = p0.clone().add(p1).multiplyScalar(0.5);
  const holder = new THREE.Group();
  mesh.position.copy(mid);
  if (len >= 1e-6) {
    mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), p1.clone().sub(p0).normalize());
  }
  holder.add(mesh);
  return holder;
}

function boxMesh(b, material) {
  const geom = new THREE.BoxGeometry(...b.size_m);
  const mesh = new THREE.Mesh(geom, material);
  const holder = new THREE.Group();
  const X = cellPose(b.center);
  mesh.applyMatrix4(matrixFromRowMajor(X));
  holder.add(mesh);
  return holder;
}

export class CellView {
  constructor(canvas) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(BACKGROUND);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(6, -4, 4);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(2.8, 1.7, 0.6);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x334155, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(3, -2, 6);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(12, 24, 0x3f4856, 0x2a313c);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(2.8, 1.7, 0);
    this.scene.add(grid);
    this.cellGroup = new THREE.Group();
    this.cageGroup = new THREE.Group();
    this.heldGroup = new THREE.Group();
    this.movingMeshes = new Map();  // bar id -> mesh of the bar moving during playback
    this.selectionGroup = new THREE.Group();
    this.workGroup = new THREE.Group();  // the glow around the live build's bar in work
    this.scene.add(this.cellGroup, this.cageGroup, this.heldGroup, this.selectionGroup, this.workGroup);
    this.robots = [];
    this.bars = new Map();      // bar id -> {group mesh, vertex range, base colour}
    this.faceToBar = [];        // per group mesh: Int32Array face index -> bar id
    this.onBarClick = null;
    this.raycaster = new THREE.Raycaster();
    canvas.addEventListener('click', (e) => this.pick(e));
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
    // Renders on demand: only a frame after something changed (swiftshader WebGL on a shared
    // machine would otherwise spend a core redrawing a still picture).
    this.dirty = true;
    this.controls.addEventListener('change', () => this.invalidate());
    const loop = () => {
      this.controls.update();
      if (this.dirty) {
        this.dirty = false;
        this.renderer.render(this.scene, this.camera);
        this.frames = (this.frames ?? 0) + 1;
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  // Asks for a new frame (every method that changes the scene calls it).
  invalidate() { this.dirty = true; }

  resize() {
    this.invalidate();
    const w = this.canvas.clientWidth || 800, h = this.canvas.clientHeight || 600;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  // Static cell: table, fixture supports, rails, and the three robots (gantry + arm + tool).
  setCell(cell) {
    this.invalidate();
    this.cellGroup.clear();
    this.robots = [];
    this.prepared = prepareCell(cell);
    const structure = new THREE.MeshStandardMaterial({ color: 0x64748b, roughness: 0.8 });
    const table = cell.table;
    const tableBox = { center: { xyz_m: [table.top_center_xyz_m[0], table.top_center_xyz_m[1],
      table.top_center_xyz_m[2] - table.size_m[2] / 2] }, size_m: table.size_m };
    this.cellGroup.add(boxMesh(tableBox, new THREE.MeshStandardMaterial({ color: 0x475569 })));
    const X_CellFixture = cellPose(cell.fixture.pose);
    for (const s of cell.fixture.supports) {
      const g = boxMesh(s, structure);
      g.applyMatrix4(matrixFromRowMajor(X_CellFixture));
      this.cellGroup.add(g);
    }
    for (const b of cell.static_boxes ?? []) this.cellGroup.add(boxMesh(b, structure));
    const robotColors = [0xf97316, 0x38bdf8, 0xf97316];
    cell.robots.forEach((r, i) => {
      const arm = cell.arms[r.arm];
      const tool = cell.tools[r.tool];
      const mat = new THREE.MeshStandardMaterial({ color: robotColors[i % 3], roughness: 0.5 });
      const toolMat = new THREE.MeshStandardMaterial({ color: 0xd1d5db, roughness: 0.4 });
      // The gantry structure is see-through so that it does not hide the arms and the cage.
      const gantryMat = new THREE.MeshStandardMaterial({ color: 0x94a3b8, roughness: 0.7, transparent: true, opacity: 0.3, depthWrite: false });
      const frames = {};
      const frameGroup = (name) => {
        if (!frames[name]) {
          frames[name] = new THREE.Group();
          frames[name].matrixAutoUpdate = false;
          this.cellGroup.add(frames[name]);
        }
        return frames[name];
      };
      for (const c of arm.collision.capsules) frameGroup(c.frame).add(capsuleMesh(c, mat));
      for (const b of arm.collision.boxes ?? []) frameGroup(b.frame).add(boxMesh(b, mat));
      for (const c of tool.capsules ?? []) frameGroup(c.frame).add(capsuleMesh(c, toolMat));
      for (const b of tool.boxes ?? []) frameGroup(b.frame).add(boxMesh(b, toolMat));
      for (const b of cell.gantry.boxes ?? []) frameGroup(b.frame).add(boxMesh(b, gantryMat));
      this.robots.push({ frames });
    });
    this.setState(null);
  }

  // Poses the robots from a 27-vector (CellModel joint order); null = home.
  setState(q27) {
    this.invalidate();
    if (!this.prepared) return;
    const q = q27 ?? homeOf(this.prepared.cell);
    this.robots.forEach((robot, r) => {
      const F = robotFrames(this.prepared, r, q.slice(r * DOF_PER_ROBOT, (r + 1) * DOF_PER_ROBOT));
      for (const [name, group] of Object.entries(robot.frames)) {
        if (F[name]) group.matrix.copy(matrixFromRowMajor(F[name]));
      }
    });
  }

  // The cage from the geometry endpoint: {placement: pose, bars: [{id, mark, group,
  // diameter_m, centerline_m: [[x,y,z],...] (cage frame)}], supports: [...]}.
  setCage(geometry) {
    this.invalidate();
    this.cageGroup.clear();
    this.ghostMesh = null;
    this.workGroup.clear();
    this.workBar = null;
    this.heldGroup.clear();
    this.movingMeshes.clear();
    this.setTieMarkers([]);
    this.selectionGroup.clear();
    this.selected = undefined;
    this.bars.clear();
    this.meshes = [];
    this.geometry = geometry;
    const X = geometry.placement ? matrixFromPose(geometry.placement) : new THREE.Matrix4();
    this.X_CellCage = X;
    const groups = [...new Set(geometry.bars.map((b) => b.group || '?'))].sort();
    this.groupColor = new Map(groups.map((g, i) => [g, new THREE.Color(GROUP_COLORS[i % GROUP_COLORS.length])]));
    for (const g of groups) {
      const parts = [];
      const ranges = [];
      let offset = 0;
      for (const bar of geometry.bars.filter((b) => (b.group || '?') === g)) {
        const pts = bar.centerline_m.map((p) => new THREE.Vector3(...p));
        if (pts.length < 2) continue;
        const curve = new THREE.CatmullRomCurve3(pts, false, 'centripetal', 0);
        const segments = Math.min(400, Math.max(8, pts.length * 2));
        const tube = new THREE.TubeGeometry(curve, segments, Math.max(bar.diameter_m / 2, 0.002), 8, false);
        const count = tube.attributes.position.count;
        parts.push(tube);
        ranges.push({ id: bar.id, start: offset, count, faceStart: 0, faces: tube.index.count / 3 });
        offset += count;
      }
      if (!parts.length) continue;
      const merged = mergeGeometries(parts);
      const colors = new Float32Array(merged.attributes.position.count * 3);
      merged.setAttribute('color', new THREE.BufferAttribute(colors, 3));
      const mesh = new THREE.Mesh(merged, new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.55, metalness: 0.2 }));
      mesh.applyMatrix4(X);
      const faceToBar = new Int32Array(merged.index.count / 3);
      let faceOffset = 0;
      for (const r of ranges) {
        faceToBar.fill(r.id, faceOffset, faceOffset + r.faces);
        faceOffset += r.faces;
        this.bars.set(r.id, { mesh, start: r.start, count: r.count, base: this.groupColor.get(g), status: null });
      }
      mesh.userData.faceToBar = faceToBar;
      this.meshes.push(mesh);
      this.cageGroup.add(mesh);
      for (const id of ranges.map((r) => r.id)) this.paintBar(id);
    }
    const supportMat = new THREE.MeshStandardMaterial({ color: 0x78716c });
    for (const s of geometry.supports ?? []) {
      const m = new THREE.Mesh(new THREE.BoxGeometry(...s.size_m), supportMat);
      m.applyMatrix4(new THREE.Matrix4().multiplyMatrices(X, matrixFromPose(s.pose)));
      this.cageGroup.add(m);
    }
  }

  // The live build's ghosts: every bar of the cage drawn faint, colourless and a little thinner
  // than itself, so that a bar not built yet shows where it will go without looking built (a
  // built bar, drawn solid, hides its ghost). One merged mesh, made on first use.
  setGhosts(on) {
    this.invalidate();
    if (on && !this.ghostMesh && this.geometry) {
      const parts = [];
      for (const bar of this.geometry.bars) {
        if (bar.centerline_m.length < 2) continue;
        const curve = new THREE.CatmullRomCurve3(bar.centerline_m.map((p) => new THREE.Vector3(...p)), false, 'centripetal', 0);
        parts.push(new THREE.TubeGeometry(curve, Math.min(400, Math.max(8, bar.centerline_m.length * 2)),
          Math.max(bar.diameter_m / 2, 0.002) * 0.8, 6, false));
      }
      if (parts.length) {
        const mesh = new THREE.Mesh(mergeGeometries(parts), new THREE.MeshBasicMaterial({
          color: GHOST_COLOR, transparent: true, opacity: 0.22, depthWrite: false }));
        mesh.applyMatrix4(this.X_CellCage);
        mesh.raycast = () => {};  // picking goes to the bars built
        this.ghostMesh = mesh;
        this.cageGroup.add(mesh);
      }
    }
    if (this.ghostMesh) this.ghostMesh.visible = !!on;
  }

  // The live build's bar in work in the cage (placed, being tied): a glow around it in `colour`;
  // null: none.
  setWorkBar(id, colour) {
    this.invalidate();
    if (this.workBar?.id === id && this.workBar?.colour === colour) return;
    this.workGroup.clear();
    this.workBar = id === null || id === undefined ? null : { id, colour };
    const bar = this.workBar && this.geometry?.bars.find((b) => b.id === id);
    if (!bar || bar.centerline_m.length < 2) return;
    const halo = haloMesh(bar, colour);
    halo.applyMatrix4(this.X_CellCage);
    this.workGroup.add(halo);
  }

  // Whether the ghosts are shown (for the tests and for debugging).
  ghostsShown() { return !!this.ghostMesh?.visible; }

  // Colour of one bar: its status colour, else its group colour; selection brightens it.
  paintBar(id) {
    this.invalidate();
    const b = this.bars.get(id);
    if (!b) return;
    const statusColor = b.status && STATUS_COLORS[b.status] ? new THREE.Color(STATUS_COLORS[b.status]) : null;
    let c = statusColor ?? b.base;
    if (this.selected === id) c = c.clone().lerp(new THREE.Color(1, 1, 1), 0.6);
    const attr = b.mesh.geometry.attributes.color;
    for (let i = b.start; i < b.start + b.count; i++) attr.setXYZ(i, c.r, c.g, c.b);
    attr.needsUpdate = true;
  }

  setBarStatus(id, status) {
    const b = this.bars.get(id);
    if (!b || b.status === status) return;
    b.status = status;
    this.paintBar(id);
  }

  // During playback bars not yet installed are hidden: their vertices collapse onto one point
  // (no pixels, not pickable) and come back from the saved positions when shown.
  setBarVisible(id, visible) {
    this.invalidate();
    const b = this.bars.get(id);
    if (!b || b.hidden === !visible) return;
    b.hidden = !visible;
    const attr = b.mesh.geometry.attributes.position;
    const arr = attr.array;
    if (!b.mesh.userData.positions) b.mesh.userData.positions = arr.slice();
    const saved = b.mesh.userData.positions;
    for (let i = b.start * 3; i < (b.start + b.count) * 3; i += 3) {
      if (visible) { arr[i] = saved[i]; arr[i + 1] = saved[i + 1]; arr[i + 2] = saved[i + 2]; }
      else { arr[i] = saved[b.start * 3]; arr[i + 1] = saved[b.start * 3 + 1]; arr[i + 2] = saved[b.start * 3 + 2]; }
    }
    attr.needsUpdate = true;
    if (this.selected === id) this.select(id);
  }

  // Selects bar `id`: brightened, and outlined by a thicker translucent tube so that a thin bar
  // stands out in a dense cage.
  select(id) {
    this.invalidate();
    const before = this.selected;
    this.selected = id;
    if (before !== undefined) this.paintBar(before);
    this.paintBar(id);
    this.selectionGroup.clear();
    const bar = this.geometry?.bars.find((b) => b.id === id);
    if (!bar || bar.centerline_m.length < 2 || this.bars.get(id)?.hidden) return;
    const curve = new THREE.CatmullRomCurve3(bar.centerline_m.map((p) => new THREE.Vector3(...p)), false, 'centripetal', 0);
    const tube = new THREE.TubeGeometry(curve, Math.min(400, Math.max(8, bar.centerline_m.length * 2)),
      Math.max(bar.diameter_m * 1.6, 0.012), 10, false);
    const mesh = new THREE.Mesh(tube, new THREE.MeshBasicMaterial({ color: 0xfde047, transparent: true, opacity: 0.55, depthWrite: false }));
    mesh.applyMatrix4(this.X_CellCage);
    mesh.raycast = () => {};  // picking goes to the bar itself
    this.selectionGroup.add(mesh);
  }

  // The bar being installed during playback, drawn at its cell pose X_CellBar ({xyz_m,
  // quat_wxyz}) while it lies in the fixture or is carried. The geometry's centreline is in the
  // cage frame and X_placed is the bar's pose in its place, so the moving bar's points are
  // X_CellBar * X_placed^-1 * X_CellCage * p_Cage. One mesh per bar, built once, moved by matrix.
  // `phase`: 'fixture' or 'held' (colour; the live build says 'requested' for a bar delivered
  // to the fixture). null: no moving bar.
  setMovingBar(barId, X_CellBar, X_placed, phase) {
    this.invalidate();
    for (const m of this.heldGroup.children) m.visible = false;
    if (barId === null || barId === undefined || !X_CellBar || !X_placed || !this.geometry) return;
    let mesh = this.movingMeshes.get(barId);
    if (!mesh) {
      const bar = this.geometry.bars.find((b) => b.id === barId);
      if (!bar || bar.centerline_m.length < 2) return;
      const pts = bar.centerline_m.map((p) => new THREE.Vector3(...p));
      const curve = new THREE.CatmullRomCurve3(pts, false, 'centripetal', 0);
      const tube = new THREE.TubeGeometry(curve, Math.min(400, Math.max(8, pts.length * 2)),
        Math.max(bar.diameter_m / 2, 0.002), 8, false);
      mesh = new THREE.Mesh(tube, new THREE.MeshStandardMaterial({ color: STATUS_COLORS.picked, roughness: 0.5 }));
      mesh.matrixAutoUpdate = false;
      mesh.raycast = () => {};
      // A glow around it: a thin bar in the grippers is easy to miss.
      const halo = haloMesh(bar, STATUS_COLORS.picked);
      mesh.add(halo);
      mesh.userData.halo = halo;
      this.movingMeshes.set(barId, mesh);
      this.heldGroup.add(mesh);
    }
    mesh.matrix.copy(matrixFromPose(X_CellBar).multiply(matrixFromPose(X_placed).invert()).multiply(this.X_CellCage));
    const colour = phase === 'fixture' ? '#94a3b8' : phase === 'requested' ? STATUS_COLORS.requested : STATUS_COLORS.picked;
    mesh.material.color.set(colour);
    mesh.userData.halo.material.color.set(colour);
    mesh.visible = true;
    mesh.userData.bar = barId;
    mesh.userData.phase = phase;
  }

  // The moving bar shown now: {bar, phase} or null (for the tests and for debugging).
  movingBar() {
    const m = this.heldGroup.children.find((c) => c.visible);
    return m ? { bar: m.userData.bar, phase: m.userData.phase } : null;
  }

  // Tie markers for playback: [{tie, t, robot (1-based), q (27)}], each drawn as a small sphere
  // where the tying robot's TCP is at its dwell (forward kinematics of the plan's joints).
  setTieMarkers(ties) {
    this.invalidate();
    if (this.tieMesh) { this.scene.remove(this.tieMesh); this.tieMesh.geometry.dispose(); this.tieMesh = null; }
    this.tieTimes = [];
    if (!ties.length || !this.prepared) return;
    const sorted = [...ties].sort((a, b) => a.t - b.t);
    const mesh = new THREE.InstancedMesh(new THREE.SphereGeometry(0.018, 12, 10),
      new THREE.MeshStandardMaterial({ color: 0xff4fd8, emissive: 0x9d174d }), sorted.length);
    const m = new THREE.Matrix4();
    sorted.forEach((tie, i) => {
      const r = (tie.robot ?? 2) - 1;
      const F = robotFrames(this.prepared, r, tie.q.slice(r * DOF_PER_ROBOT, (r + 1) * DOF_PER_ROBOT));
      m.makeTranslation(F.tcp[3], F.tcp[7], F.tcp[11]);
      mesh.setMatrixAt(i, m);
    });
    mesh.instanceMatrix.needsUpdate = true;
    mesh.count = 0;
    mesh.frustumCulled = false;  // its bounds change with the count
    mesh.raycast = () => {};
    this.tieMesh = mesh;
    this.tieTimes = sorted.map((x) => x.t);
    this.scene.add(mesh);
  }

  // Shows the ties made by time t (seconds on the playback axis). Returns how many.
  showTiesUntil(t) {
    this.invalidate();
    if (!this.tieMesh) return 0;
    let k = 0;
    while (k < this.tieTimes.length && this.tieTimes[k] <= t) k++;
    this.tieMesh.count = k;
    return k;
  }

  // Removes the cage (signed out, or before another cage loads).
  clearCage() {
    this.invalidate();
    this.cageGroup.clear();
    this.ghostMesh = null;
    this.workGroup.clear();
    this.workBar = null;
    this.selectionGroup.clear();
    this.heldGroup.clear();
    this.movingMeshes.clear();
    this.setTieMarkers([]);
    this.bars.clear();
    this.meshes = [];
    this.geometry = null;
    this.selected = undefined;
  }

  // Frames the cage (else the cell): looks at it from the front-left and above, across its
  // longest horizontal extent, from just far enough that every corner of its box is in view.
  // `what`: 'cage' (default; the cell when there is no cage) or 'work' (the cage and the arms
  // around it: for playback).
  fitToView(what = 'cage') {
    this.invalidate();
    const target = this.cageGroup.children.length ? this.cageGroup : this.cellGroup;
    const box = new THREE.Box3().setFromObject(target);
    if (what === 'work' && this.prepared) {
      // The arms as they stand now (at home they are near the fixture the bars come from).
      for (const r of this.robots) {
        for (const [name, g] of Object.entries(r.frames)) if (name !== 'bridge' && name !== 'gantry') box.expandByObject(g);
      }
    }
    if (box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    // Viewing direction: perpendicular to the long horizontal axis, 35 degrees from above (under
    // the gantry bridges), turned 25 degrees so that the ends read in depth.
    const alongX = size.x >= size.y;
    const side = alongX ? new THREE.Vector3(0, -1, 0) : new THREE.Vector3(1, 0, 0);
    const along = alongX ? new THREE.Vector3(1, 0, 0) : new THREE.Vector3(0, 1, 0);
    const dir = side.multiplyScalar(Math.cos(0.44)).add(along.multiplyScalar(-Math.sin(0.44)));
    const elevation = what === 'work' ? 0.95 : 0.61;  // playback looks down past the bridges
    dir.multiplyScalar(Math.cos(elevation)).add(new THREE.Vector3(0, 0, Math.sin(elevation))).normalize();
    // Camera basis for that direction (z up), then the distance at which each corner fits.
    const back = dir.clone();
    const right = new THREE.Vector3(0, 0, 1).cross(back).normalize();
    const up = back.clone().cross(right);
    const tanV = Math.tan(THREE.MathUtils.degToRad(this.camera.fov / 2));
    const tanH = tanV * this.camera.aspect;
    let distance = 0;
    for (let i = 0; i < 8; i++) {
      const p = new THREE.Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y,
        i & 4 ? box.max.z : box.min.z).sub(center);
      const toward = p.dot(back);  // corners toward the camera need more room
      distance = Math.max(distance, Math.abs(p.dot(right)) / tanH + toward, Math.abs(p.dot(up)) / tanV + toward);
    }
    distance *= what === 'work' ? 0.8 : 1.08;  // a margin around the cage; the corner bound is loose for the arms' box
    this.controls.target.copy(center);
    this.camera.position.copy(center.clone().addScaledVector(back, distance));
    const extent = size.length();
    this.camera.near = Math.max(distance - extent, distance / 50) / 4;
    this.camera.far = distance + extent * 50;
    this.camera.updateProjectionMatrix();
    this.controls.update();
  }

  // The first bar under canvas point (x, y) in CSS pixels, or null.
  barAt(x, y) {
    if (!this.meshes?.length) return null;
    const ndc = new THREE.Vector2((x / this.canvas.clientWidth) * 2 - 1, -(y / this.canvas.clientHeight) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    for (const hit of this.raycaster.intersectObjects(this.meshes, false)) {
      const id = hit.object.userData.faceToBar[hit.faceIndex];
      if (!this.bars.get(id)?.hidden) return id;
    }
    return null;
  }

  // A whole-pixel point of the canvas where bar `id` is the first bar hit, near the middle of
  // its centreline, or null. For the end-to-end tests (click a bar) and for debugging.
  pixelOnBar(id) {
    const bar = this.geometry?.bars.find((b) => b.id === id);
    if (!bar) return null;
    const pts = bar.centerline_m;
    const mid = new THREE.Vector3(...pts[Math.floor(pts.length / 2)]);
    if (pts.length === 2) mid.lerp(new THREE.Vector3(...pts[0]), 0.5);
    const v = mid.applyMatrix4(this.X_CellCage).project(this.camera);
    const cx = Math.round(((v.x + 1) / 2) * this.canvas.clientWidth);
    const cy = Math.round(((1 - v.y) / 2) * this.canvas.clientHeight);
    for (let r = 0; r <= 4; r++) {
      for (let dx = -r; dx <= r; dx++) {
        for (let dy = -r; dy <= r; dy++) {
          if (Math.max(Math.abs(dx), Math.abs(dy)) !== r) continue;
          if (this.barAt(cx + dx, cy + dy) === id) return { x: cx + dx, y: cy + dy };
        }
      }
    }
    return null;
  }

  pick(event) {
    const rect = this.canvas.getBoundingClientRect();
    const id = this.barAt(event.clientX - rect.left, event.clientY - rect.top);
    if (id === null) return;
    this.select(id);
    this.onBarClick?.(id);
  }
}

// A translucent tube around a bar (cage frame), thicker than the bar: a glow that picks it out.
function haloMesh(bar, colour) {
  const curve = new THREE.CatmullRomCurve3(bar.centerline_m.map((p) => new THREE.Vector3(...p)), false, 'centripetal', 0);
  const tube = new THREE.TubeGeometry(curve, Math.min(400, Math.max(8, bar.centerline_m.length * 2)),
    Math.max(bar.diameter_m * 1.6, 0.012), 10, false);
  const mesh = new THREE.Mesh(tube, new THREE.MeshBasicMaterial({ color: colour, transparent: true, opacity: 0.4, depthWrite: false }));
  mesh.raycast = () => {};
  return mesh;
}

function homeOf(cell) {
  const q = [];
  for (const r of cell.robots) q.push(...r.home.gantry_xyz_m, ...r.home.arm_deg.map((v) => v * Math.PI / 180));
  return q;
}

// Merges indexed BufferGeometries with position/normal attributes (what TubeGeometry makes).
function mergeGeometries(parts) {
  let vertices = 0, indices = 0;
  for (const p of parts) { vertices += p.attributes.position.count; indices += p.index.count; }
  const pos = new Float32Array(vertices * 3), nrm = new Float32Array(vertices * 3);
  const idx = new Uint32Array(indices);
  let v = 0, i = 0;
  for (const p of parts) {
    pos.set(p.attributes.position.array, v * 3);
    nrm.set(p.attributes.normal.array, v * 3);
    const src = p.index.array;
    for (let k = 0; k < src.length; k++) idx[i + k] = src[k] + v;
    v += p.attributes.position.count;
    i += src.length;
    p.dispose();
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  g.setAttribute('normal', new THREE.BufferAttribute(nrm, 3));
  g.setIndex(new THREE.BufferAttribute(idx, 1));
  return g;
}

export { multiply };
