// kinchain view: FK of the compiled chain, the scene drawn with meshcat's bundled three.js, the side panel.
// The FK mirrors kinchain.robot.chain.fk_chain_numpy (same products in the same order):
//   T_i = T_{i-1} @ pre[i] @ M_i(v_i) @ post[i],  v = coupling @ q + qoffset,  fk = T_m @ tool.
// Matrices are plain arrays of 16 numbers, row-major, as the JSON blob holds them.
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("kc-data").textContent);
  const C = D.chain;
  const m = C.pre.length, n = D.n;
  const DEG = 180 / Math.PI;

  // -- 4x4 algebra --------------------------------------------------------------------------------
  function mul(A, B) {
    const R = new Array(16);
    for (let i = 0; i < 4; i++) {
      for (let j = 0; j < 4; j++) {
        R[4 * i + j] = A[4 * i] * B[j] + A[4 * i + 1] * B[4 + j] + A[4 * i + 2] * B[8 + j] + A[4 * i + 3] * B[12 + j];
      }
    }
    return R;
  }
  function motion(axis, prismatic, v) {
    if (prismatic) return [1, 0, 0, v * axis[0], 0, 1, 0, v * axis[1], 0, 0, 1, v * axis[2], 0, 0, 0, 1];
    const x = axis[0], y = axis[1], z = axis[2], c = Math.cos(v), s = Math.sin(v), t = 1 - c;
    return [t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0,
            t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0,
            t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0,
            0, 0, 0, 1];
  }
  function jointValues(q) {
    const v = new Array(m);
    for (let i = 0; i < m; i++) {
      let s = 0;
      if (C.coupling) { for (let j = 0; j < n; j++) s += q[j] * C.coupling[i][j]; } else { s = q[i]; }
      v[i] = s + C.qoffset[i];
    }
    return v;
  }
  // frames[0] = base, frames[i] = link i, the last one with the tool (as robot.fk_all); joints[i] = T_{i-1} @ pre[i]
  function fkAll(q) {
    const v = jointValues(q);
    let T = C.base.slice();
    const frames = [T], joints = [];
    for (let i = 0; i < m; i++) {
      const J = mul(T, C.pre[i]);
      joints.push(J);
      T = mul(mul(J, motion(C.axis[i], C.prismatic[i], v[i])), C.post[i]);
      frames.push(T);
    }
    const flange = T;
    frames[m] = mul(T, C.tool);
    return { frames: frames, joints: joints, flange: flange };
  }

  // -- number formats (as kinchain fk: cli/_common.format_matrix, 4 decimals) ---------------------
  function fmt4(x) { return (Math.abs(x) < 0.5e-4 ? 0 : x).toFixed(4); }
  function formatMatrix(T) {
    const cells = [];
    for (let i = 0; i < 4; i++) cells.push([0, 1, 2, 3].map(j => fmt4(T[4 * i + j])));
    const width = Math.max(...cells.flat().map(c => c.length)) + 2;
    return cells.map(row => row.map(c => c.padStart(width)).join("")).join("\n");
  }
  // roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll) (so3.to_rpy; yaw = 0 at pitch +-90 deg)
  function toRpy(T) {
    const r11 = T[0], r21 = T[4], r31 = T[8], r32 = T[9], r33 = T[10];
    const cp = Math.hypot(r11, r21);
    if (cp < 1e-12) return [Math.atan2(-T[6], T[5]), Math.atan2(-r31, cp), 0];
    return [Math.atan2(r32, r33), Math.atan2(-r31, cp), Math.atan2(r21, r11)];
  }
  function fromRpy(xyz, rpy) {
    const [r, p, y] = rpy, cr = Math.cos(r), sr = Math.sin(r), cp = Math.cos(p), sp = Math.sin(p),
      cy = Math.cos(y), sy = Math.sin(y);
    return [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, xyz[0],
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, xyz[1],
            -sp, cp * sr, cp * cr, xyz[2], 0, 0, 0, 1];
  }

  // -- state ------------------------------------------------------------------------------------------
  let q = D.q.slice();
  let fk = fkAll(q);
  const api = window.kinchain = {
    ready: false, n: n, jointNames: D.jointNames.slice(), unit: D.unit, frame: 0, playing: false,
    lastUpdateMs: NaN, readyMs: NaN,
  };

  // -- scene ------------------------------------------------------------------------------------------
  const THREE = MeshCat.THREE;
  const viewer = new MeshCat.Viewer(document.getElementById("kc-scene"));
  if (viewer.gui) viewer.gui.domElement.style.display = "none";   // meshcat's own control panel: not used here
  for (const p of ["/Grid", "/Axes"]) viewer.handle_command({ type: "set_property", path: p, property: "visible", value: false });
  viewer.handle_command({ type: "set_property", path: "/Background", property: "top_color", value: [1, 1, 1] });
  viewer.handle_command({ type: "set_property", path: "/Background", property: "bottom_color", value: [0.82, 0.85, 0.9] });
  const L = D.reach;
  const root = viewer.scene_tree.find(["kinchain"]).object;      // meshcat's scene is z-up
  root.scale.setScalar(1 / L);                                   // the arm is about one unit big in the scene
  const material = (color, opts) => new THREE.MeshLambertMaterial(Object.assign({ color: color }, opts || {}));
  const MAT = {
    link: material(0x7b2d8e), revolute: material(0xf0a020), prismatic: material(0x20a0a0),
    axes: [material(0xe00000), material(0x00a000), material(0x0000e0)], path: material(0xd0208c),
    target: material(0x00a0e0, { transparent: true, opacity: 0.6 }),
  };
  const unitCylinder = new THREE.CylinderGeometry(1, 1, 1, 20);   // along y, centred
  const unitBox = new THREE.BoxGeometry(1, 1, 1);
  const Y = new THREE.Vector3(0, 1, 0);

  function placeBetween(obj, a, b, radius) {          // a cylinder from point a to b (model units)
    const d = new THREE.Vector3(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    const len = d.length();
    obj.visible = len > 1e-9 * L;
    if (!obj.visible) return;
    obj.position.set((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2);
    obj.quaternion.setFromUnitVectors(Y, d.divideScalar(len));
    obj.scale.set(radius, len, radius);
  }
  function setMatrix(obj, T) {                         // obj posed by a row-major 4x4
    obj.matrixAutoUpdate = false;
    obj.matrix.set(...T);
    obj.matrixWorldNeedsUpdate = true;
  }
  const origin = T => [T[3], T[7], T[11]];
  const column = (T, j) => [T[j], T[4 + j], T[8 + j]];

  function triad(size) {                               // x, y, z = red, green, blue cylinders
    const g = new THREE.Group();
    const dirs = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
    dirs.forEach((dir, k) => {
      const c = new THREE.Mesh(unitCylinder, MAT.axes[k]);
      placeBetween(c, [0, 0, 0], dir.map(x => x * size), size * 0.045);
      g.add(c);
    });
    return g;
  }
  const stick = new THREE.Group(); root.add(stick);
  const linkSegments = [];
  const nPoints = 2 * m + 2;                             // base, (joint, link origin) per motion, tool
  for (let k = 0; k < nPoints - 1; k++) { const c = new THREE.Mesh(unitCylinder, MAT.link); stick.add(c); linkSegments.push(c); }
  const jointMarkers = C.prismatic.map(p => { const c = new THREE.Mesh(p ? unitBox : unitCylinder, p ? MAT.prismatic : MAT.revolute); stick.add(c); return c; });
  const baseTriad = triad(0.15 * L), toolTriad = triad(0.12 * L);
  root.add(baseTriad); root.add(toolTriad);
  const linkTriads = [];
  for (let i = 1; i < m; i++) { const t = triad(0.08 * L); t.visible = false; root.add(t); linkTriads.push(t); }

  // floor grid in the base frame's z = 0 plane (lower if the arm starts below it), about twice the reach
  const floor = (function grid() {
    const step = Math.pow(10, Math.floor(Math.log10(L / 4)));
    const cells = Math.max(4, 2 * Math.ceil(L / step));
    const g = new THREE.GridHelper(cells * step, cells, 0x888888, 0xcccccc);
    g.rotation.x = Math.PI / 2;
    root.add(g);
    return g;
  })();

  // visual geometry of URDF robots (robot.visuals): primitives and inlined meshes
  const visuals = [];
  function visualMaterial(v) {
    if (!v.rgba) return material(0xb0b0b8);
    const col = new THREE.Color(v.rgba[0], v.rgba[1], v.rgba[2]);
    return material(col, v.rgba[3] < 1 ? { transparent: true, opacity: v.rgba[3] } : {});
  }
  let meshCount = 0;
  function meshGeometry(mesh) {
    const id = meshCount++;
    const json = { type: "_meshfile_geometry", format: mesh.format, uuid: THREE.MathUtils.generateUUID() };
    if (mesh.base64 !== undefined) {
      const bin = atob(mesh.base64), bytes = new Uint8Array(bin.length);
      for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
      json.data = bytes;
    } else json.data = mesh.text;
    const path = "/kinchain_meshes/" + id;
    viewer.handle_command({ type: "set_object", path: path, object: {
      metadata: { version: 4.5, type: "Object" }, geometries: [json],
      materials: [{ uuid: "kc-mat-" + id, type: "MeshLambertMaterial", color: 0xb0b0b8 }],
      object: { uuid: THREE.MathUtils.generateUUID(), type: "Mesh", geometry: json.uuid, material: "kc-mat-" + id },
    } });
    const node = viewer.scene_tree.find(path.split("/").filter(Boolean).concat(["<object>"]));
    const geometry = node.object.geometry;
    viewer.handle_command({ type: "delete", path: path });
    return geometry;
  }
  // a capsule along z: radius r, straight part of length h (a lathe of its outline about y, turned onto z)
  function capsuleGeometry(r, h) {
    const pts = [];
    for (let k = 0; k <= 12; k++) { const a = -Math.PI / 2 + Math.PI / 2 * k / 12; pts.push(new THREE.Vector2(r * Math.cos(a), -h / 2 + r * Math.sin(a))); }
    for (let k = 0; k <= 12; k++) { const a = Math.PI / 2 * k / 12; pts.push(new THREE.Vector2(r * Math.cos(a), h / 2 + r * Math.sin(a))); }
    return new THREE.LatheGeometry(pts, 32);
  }
  // {geom, pre} for a visual or collision entry (box, cylinder, sphere, capsule, mesh); null when not drawable
  function shapeGeometry(v) {
    let geom, pre = new THREE.Matrix4();
    if (v.geometry === "box") { geom = new THREE.BoxGeometry(v.size[0], v.size[1], v.size[2]); }
    else if (v.geometry === "cylinder") { geom = new THREE.CylinderGeometry(v.size[0], v.size[0], v.size[1], 32); pre.makeRotationX(Math.PI / 2); }
    else if (v.geometry === "capsule") { geom = capsuleGeometry(v.size[0], v.size[1]); pre.makeRotationX(Math.PI / 2); }
    else if (v.geometry === "sphere") { geom = new THREE.SphereGeometry(v.size[0], 32, 16); }
    else { try { geom = meshGeometry(v.mesh); } catch (e) { console.error("kinchain: mesh not drawn", e); return null; }
      pre.makeScale(v.size[0], v.size[1], v.size[2]); }
    return { geom: geom, pre: pre };
  }
  for (const v of D.visuals) {
    const shape = shapeGeometry(v);
    if (!shape) continue;
    const geom = shape.geom, pre = shape.pre;
    const obj = new THREE.Mesh(geom, visualMaterial(v));
    const holder = new THREE.Group(); holder.add(obj);
    obj.matrixAutoUpdate = false; obj.matrix.copy(pre);
    root.add(holder);
    visuals.push({ data: v, holder: holder });
  }
  api.visualCount = visuals.length;

  // tool path of the trajectory, from the page's own FK
  const traj = D.trajectory;
  let pathPoints = [];
  if (traj) {
    pathPoints = traj.q.map(row => origin(fkAll(row).frames[m]));
    const pts = pathPoints.map(p => new THREE.Vector3(p[0], p[1], p[2]));
    const g = new THREE.Group();
    for (let k = 0; k + 1 < pts.length; k++) {
      const c = new THREE.Mesh(unitCylinder, MAT.path);
      placeBetween(c, pathPoints[k], pathPoints[k + 1], 0.006 * L);
      g.add(c);
    }
    root.add(g);
  }
  const targetMarker = new THREE.Group();
  { const s = new THREE.Mesh(new THREE.SphereGeometry(0.025 * L, 20, 10), MAT.target); targetMarker.add(s); targetMarker.add(triad(0.08 * L)); }
  targetMarker.visible = false; root.add(targetMarker);
  // the tool's drag handle (a translucent ball at the tool origin; see "drag the tool's handle" below)
  const handle = new THREE.Mesh(new THREE.SphereGeometry(0.05 * L, 20, 10), material(0x00a0e0, { transparent: true, opacity: 0.3 }));
  root.add(handle);

  const stickBox = document.getElementById("kc-stick");
  const framesBox = document.getElementById("kc-frames");
  function draw() {
    const F = fk.frames, J = fk.joints;
    const pts = [origin(F[0])];
    for (let i = 0; i < m; i++) { pts.push(origin(J[i])); pts.push(origin(i === m - 1 ? fk.flange : F[i + 1])); }
    pts.push(origin(F[m]));
    for (let k = 0; k < linkSegments.length; k++) placeBetween(linkSegments[k], pts[k], pts[k + 1], 0.02 * L);
    for (let i = 0; i < m; i++) {
      const a = column(J[i], 0).map((_, r) => J[i][4 * r] * C.axis[i][0] + J[i][4 * r + 1] * C.axis[i][1] + J[i][4 * r + 2] * C.axis[i][2]);
      const o = origin(J[i]), h = 0.05 * L;
      placeBetween(jointMarkers[i], [o[0] - a[0] * h, o[1] - a[1] * h, o[2] - a[2] * h], [o[0] + a[0] * h, o[1] + a[1] * h, o[2] + a[2] * h],
        C.prismatic[i] ? 0.05 * L : 0.035 * L);
    }
    setMatrix(baseTriad, F[0]); setMatrix(toolTriad, F[m]);
    handle.position.set(F[m][3], F[m][7], F[m][11]);
    linkTriads.forEach((t, k) => { setMatrix(t, F[k + 1]); t.visible = framesBox.checked; });
    for (const v of visuals) setMatrix(v.holder, mul(F[v.data.frame], v.data.T));
    stick.visible = stickBox.checked;
    viewer.set_dirty();
  }

  // -- panel ------------------------------------------------------------------------------------------
  const $ = id => document.getElementById(id);
  $("kc-title").textContent = (D.name || "robot") + " (" + n + " joints, " + D.unit + ")";
  document.title = "kinchain view: " + (D.name || "robot");
  const sliders = [], outputs = [];
  const toSlider = (i, x) => D.revolute[i] ? x * DEG : x;
  const fromSlider = (i, x) => D.revolute[i] ? x / DEG : x;
  for (let i = 0; i < n; i++) {
    const row = document.createElement("div"); row.className = "kc-joint-row";
    const lab = document.createElement("label"); lab.textContent = D.jointNames[i]; lab.htmlFor = "kc-joint-" + i;
    const s = document.createElement("input");
    Object.assign(s, { type: "range", className: "kc-joint", id: "kc-joint-" + i });
    s.dataset.joint = String(i);
    const lo = toSlider(i, D.range[i][0]), hi = toSlider(i, D.range[i][1]);
    s.min = String(lo); s.max = String(hi); s.step = String(D.revolute[i] ? 0.1 : (hi - lo) / 1000);
    const out = document.createElement("output"); out.id = "kc-value-" + i;
    s.addEventListener("input", () => { const t0 = performance.now(); q[i] = fromSlider(i, parseFloat(s.value)); update(false); api.lastUpdateMs = performance.now() - t0; });
    row.append(lab, s, out); $("kc-joints").append(row);
    sliders.push(s); outputs.push(out);
  }
  for (const [name, cq] of Object.entries(D.configs)) {
    const b = document.createElement("button"); b.type = "button"; b.className = "kc-config"; b.dataset.config = name;
    b.textContent = name; b.addEventListener("click", () => api.setQ(cq)); $("kc-configs").append(b);
  }
  if (!D.visuals.length) $("kc-stick-box").hidden = true;
  stickBox.checked = D.stick;
  stickBox.addEventListener("change", () => draw());
  framesBox.addEventListener("change", () => draw());
  if (D.dh) {
    $("kc-dh-box").hidden = false;
    $("kc-dh-title").textContent = "DH table (" + D.dh.convention + ")";
    const head = "<tr>" + D.dh.header.map(h => "<th>" + h + "</th>").join("") + "</tr>";
    const esc = s => String(s).replace(/[&<>"]/g, ch => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[ch]));
    $("kc-dh").innerHTML = head + D.dh.rows.map(r => "<tr>" + r.map(c => "<td>" + esc(c) + "</td>").join("") + "</tr>").join("");
  }
  function readout() {
    const T = fk.frames[m];
    $("kc-pose").textContent = formatMatrix(T);
    const rpy = toRpy(T).map(a => (Math.abs(a * DEG) < 0.005 ? 0 : a * DEG).toFixed(2));
    $("kc-xyzrpy").textContent = "xyz [" + D.unit + "]: " + [T[3], T[7], T[11]].map(fmt4).join("  ") +
      "\nrpy [deg]: " + rpy.join("  ");
    for (let i = 0; i < n; i++) {
      outputs[i].textContent = D.revolute[i] ? (q[i] * DEG).toFixed(2) + "\u00b0" : q[i].toFixed(4) + " " + D.unit;
    }
  }
  const updateHooks = [];            // functions (fk, q) run after every redraw (scene.js: the collision check)
  function update(moveSliders) {
    fk = fkAll(q);
    if (moveSliders) sliders.forEach((s, i) => { s.value = String(toSlider(i, q[i])); });
    draw(); readout();
    for (const h of updateHooks) h(fk, q);
    viewer.render();                 // redraw now (meshcat would on the next animation frame)
  }

  // trajectory playback
  if (traj) {
    $("kc-traj-box").hidden = false;
    const scrub = $("kc-scrub"); scrub.max = String(traj.q.length - 1);
    const label = () => { $("kc-frame-label").textContent = (api.frame + 1) + "/" + traj.q.length + "  t = " + traj.t[api.frame].toFixed(3) + " s"; };
    const goto = k => { api.frame = k; scrub.value = String(k); q = traj.q[k].slice(); update(true); label(); };
    scrub.addEventListener("input", () => { api.pause(); goto(parseInt(scrub.value, 10)); });
    let resolveDone = null;
    api.play = function () {
      if (api.playing) return api.done;
      api.playing = true; $("kc-play").textContent = "pause";
      const N = traj.q.length, t0 = traj.t[0], span = traj.t[N - 1] - t0;
      const start = api.frame >= N - 1 ? 0 : api.frame;
      const wall0 = performance.now() - (span > 0 ? (traj.t[start] - t0) * 1000 : 0);
      let k = start;
      api.done = new Promise(res => { resolveDone = res; });
      const step = () => {
        if (!api.playing) return;
        if (span > 0) {
          const el = (performance.now() - wall0) / 1000 + t0;
          while (k < N - 1 && traj.t[k + 1] <= el) k++;
        } else k = Math.min(k + 1, N - 1);
        goto(k);
        if (k >= N - 1) { api.playing = false; $("kc-play").textContent = "play"; resolveDone(k); return; }
        requestAnimationFrame(step);
      };
      goto(k); requestAnimationFrame(step);
      return api.done;
    };
    api.pause = function () { if (api.playing) { api.playing = false; $("kc-play").textContent = "play"; if (resolveDone) resolveDone(api.frame); } };
    $("kc-play").addEventListener("click", () => { if (api.playing) api.pause(); else api.play(); });
    api.frameCount = traj.q.length;
    label();
  } else {
    api.play = () => Promise.resolve(0);
    api.pause = () => {};
    api.frameCount = 0;
  }

  // -- IK in the page: damped least squares within the limits, checked by a fresh FK -----------------
  function jacobian(f) {            // (6, n) in the base frame, rows vx vy vz wx wy wz
    const pt = origin(f.frames[m]);
    const Jm = [];
    for (let i = 0; i < m; i++) {
      const Ji = f.joints[i], ax = C.axis[i];
      const z = [0, 1, 2].map(r => Ji[4 * r] * ax[0] + Ji[4 * r + 1] * ax[1] + Ji[4 * r + 2] * ax[2]);
      if (C.prismatic[i]) Jm.push([z[0], z[1], z[2], 0, 0, 0]);
      else {
        const o = origin(Ji), d = [pt[0] - o[0], pt[1] - o[1], pt[2] - o[2]];
        Jm.push([z[1] * d[2] - z[2] * d[1], z[2] * d[0] - z[0] * d[2], z[0] * d[1] - z[1] * d[0], z[0], z[1], z[2]]);
      }
    }
    const J = [];                      // J[row][col] over the n independent variables
    for (let r = 0; r < 6; r++) {
      J.push(new Array(n).fill(0));
      for (let i = 0; i < m; i++) {
        if (C.coupling) { for (let j = 0; j < n; j++) J[r][j] += Jm[i][r] * C.coupling[i][j]; } else J[r][i] += Jm[i][r];
      }
    }
    return J;
  }
  function poseError(T, G) {        // [position error, rotation vector of R_G R_T^T] in the base frame
    const e = [G[3] - T[3], G[7] - T[7], G[11] - T[11]];
    const R = [];                       // R = R_G @ R_T^T
    for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) R.push(G[4 * i] * T[4 * j] + G[4 * i + 1] * T[4 * j + 1] + G[4 * i + 2] * T[4 * j + 2]);
    const tr = R[0] + R[4] + R[8];
    const w = [R[7] - R[5], R[2] - R[6], R[3] - R[1]];
    const s = Math.hypot(w[0], w[1], w[2]) / 2, c = (tr - 1) / 2;
    const angle = Math.atan2(s, c);
    let rv;
    if (s > 1e-7) rv = w.map(x => x * angle / (2 * s));
    else if (c > 0) rv = w.map(x => x / 2);
    else {                               // angle near pi: axis from the diagonal
      const d = [R[0], R[4], R[8]], k = d.indexOf(Math.max(...d));
      const a = [0, 0, 0];
      a[k] = Math.sqrt(Math.max(0, (d[k] + 1) / 2));
      for (let j = 0; j < 3; j++) if (j !== k) a[j] = (R[3 * k + j] + R[3 * j + k]) / (4 * a[k]);
      rv = a.map(x => x * angle);
    }
    return { e: e.concat(rv), pos: Math.hypot(e[0], e[1], e[2]), rot: Math.abs(angle) };
  }
  function solve6(A, b) {            // Gaussian elimination with partial pivoting (A is 6x6, SPD here)
    const k = b.length, M = A.map((row, i) => row.concat([b[i]]));
    for (let c = 0; c < k; c++) {
      let p = c; for (let r = c + 1; r < k; r++) if (Math.abs(M[r][c]) > Math.abs(M[p][c])) p = r;
      [M[c], M[p]] = [M[p], M[c]];
      for (let r = c + 1; r < k; r++) { const f = M[r][c] / M[c][c]; for (let j = c; j <= k; j++) M[r][j] -= f * M[c][j]; }
    }
    const x = new Array(k).fill(0);
    for (let r = k - 1; r >= 0; r--) { let s = M[r][k]; for (let j = r + 1; j < k; j++) s -= M[r][j] * x[j]; x[r] = s / M[r][r]; }
    return x;
  }
  const lo = D.qlim.map((l, i) => l[0] === null ? (D.revolute[i] ? -Infinity : D.range[i][0]) : l[0]);
  const hi = D.qlim.map((l, i) => l[1] === null ? (D.revolute[i] ? Infinity : D.range[i][1]) : l[1]);
  const clip = x => x.map((v, i) => Math.min(hi[i], Math.max(lo[i], v)));
  // rows: the task rows solved for (0..5 = full pose; 0..2 = position only, the orientation is free)
  // fixed: index of a joint held at q0's value (its Jacobian column dropped), or -1
  function dls(G, q0, maxIter, rows, fixed) {
    const W = 1 / D.lengthScale;         // position errors weighed in units of the arm's length scale
    const weigh = e => rows.map(r => r < 3 ? e[r] * W : e[r]);
    const done = err => err.pos <= D.ik.tolPos * D.lengthScale && (rows.length < 6 || err.rot <= D.ik.tolRot);
    let x = clip(q0.slice()), f = fkAll(x), err = poseError(f.frames[m], G), it = 0;
    let lambda = 1e-2;
    for (; it < maxIter && !done(err); it++) {
      const Jf = jacobian(f);
      const J = rows.map(r => Jf[r].map((v, j) => j === fixed ? 0 : r < 3 ? v * W : v));
      const e = weigh(err.e);
      const E = e.reduce((s, v) => s + v * v, 0);
      const k = rows.length;
      const A = J.map((row, a) => J.map((col, b) => row.reduce((s, v, j) => s + v * col[j], 0) + (a === b ? lambda * lambda + 1e-12 : 0)));
      const y = solve6(A, e);
      const dq = new Array(n).fill(0).map((_, j) => { let s = 0; for (let r = 0; r < k; r++) s += J[r][j] * y[r]; return s; });
      const xn = clip(x.map((v, j) => v + dq[j]));
      const fn = fkAll(xn), en = poseError(fn.frames[m], G);
      const En = weigh(en.e).reduce((s, v) => s + v * v, 0);
      if (En < E) { x = xn; f = fn; err = en; lambda = Math.max(lambda / 3, 1e-9); } else { lambda = Math.min(lambda * 4, 1e3); }
    }
    return { q: x, iterations: it, err: err, done: done(err) };
  }
  // target: 16 numbers (row-major T_base_tool) or [x, y, z, roll, pitch, yaw] (rad);
  // options: maxIter (200), restarts (20, random starts within the slider ranges), seed, positionOnly (false), q0
  api.solveIK = function (target, options) {
    const opts = Object.assign({ maxIter: 200, restarts: 20, seed: 1, positionOnly: false, q0: q }, options || {});
    const G = target.length === 16 ? target.slice() : fromRpy(target.slice(0, 3), target.slice(3, 6));
    const rows = opts.positionOnly ? [0, 1, 2] : [0, 1, 2, 3, 4, 5];
    const cost = res => res.err.pos / D.lengthScale + (opts.positionOnly ? 0 : res.err.rot);
    let rnd = opts.seed >>> 0 || 1;
    const rand = () => { rnd ^= rnd << 13; rnd >>>= 0; rnd ^= rnd >>> 17; rnd ^= rnd << 5; rnd >>>= 0; return rnd / 4294967296; };
    let best = null, total = 0;
    for (let r = 0; r <= opts.restarts; r++) {
      const start = r === 0 ? opts.q0 : D.range.map(([a, b]) => a + (b - a) * rand());
      const res = dls(G, start, opts.maxIter, rows);
      total += res.iterations;
      if (!best || cost(res) < cost(best)) best = res;
      if (best.done) break;
    }
    // the honest check: a fresh FK of the returned q, within the limits, against the tolerances
    const check = poseError(fkAll(best.q).frames[m], G);
    const within = best.q.every((v, i) => v >= lo[i] && v <= hi[i]);
    const success = within && check.pos <= D.ik.tolPos * D.lengthScale && (opts.positionOnly || check.rot <= D.ik.tolRot);
    return { q: best.q, success: success, iterations: total, positionError: check.pos, rotationError: check.rot,
             positionOnly: opts.positionOnly };
  };
  const ikFields = ["x", "y", "z", "roll", "pitch", "yaw"].map((name, k) => {
    const lab = document.createElement("label");
    lab.textContent = name + (k < 3 ? " [" + D.unit + "]" : " [deg]");
    const inp = document.createElement("input"); inp.type = "number"; inp.step = "any"; inp.id = "kc-ik-" + name;
    lab.append(inp); $("kc-ik-inputs").append(lab);
    return inp;
  });
  function fillTarget() {
    const T = fk.frames[m], rpy = toRpy(T);
    [T[3], T[7], T[11]].forEach((v, k) => { ikFields[k].value = String(+v.toFixed(6)); });
    rpy.forEach((v, k) => { ikFields[3 + k].value = String(+(v * DEG).toFixed(4)); });
  }
  function showStatus(res) {
    const st = $("kc-ik-status");
    st.className = res.success ? "kc-ok" : "kc-fail";
    st.textContent = (res.success ? "solved" : "not solved (closest configuration shown)") +
      (res.positionOnly ? " (position only)" : "") + ": position error " + res.positionError.toExponential(2) + " " +
      D.unit + (res.positionOnly ? "" : ", rotation error " + res.rotationError.toExponential(2) + " rad") +
      ", " + res.iterations + " iterations";
  }
  function goToPose(G, options) {
    setMatrix(targetMarker, G); targetMarker.visible = true;
    const res = api.solveIK(G, options);
    res.target = G.slice();
    showStatus(res);
    api.setQ(res.q);
    api.lastIK = res;
    return res;
  }
  api.goTo = (xyz, rpyDeg) => {
    const G = fromRpy(xyz, rpyDeg.map(a => a / DEG));
    const res = goToPose(G);
    listSolutions(G);
    return res;
  };

  // several solutions of one target: DLS from random starts, each kept only if a fresh FK meets the
  // tolerances within the limits; duplicates (revolute differences wrapped to (-pi, pi]) merged.
  // For closed-form arms these are branches of robot.ik_all found numerically, not its closed form.
  // A 7-joint arm holds D.ik.freeJoint (ik_all's free joint) at its current value (options.free to
  // choose another), as robot.ik_all(T, free=...) does: distinct branches, not points of the self-motion.
  api.solveAll = function (target, options) {
    const opts = Object.assign({ restarts: 100, maxIter: 150, seed: 7 }, options || {});
    const G = target.length === 16 ? target.slice() : fromRpy(target.slice(0, 3), target.slice(3, 6));
    let rnd = opts.seed >>> 0 || 1;
    const rand = () => { rnd ^= rnd << 13; rnd >>>= 0; rnd ^= rnd >>> 17; rnd ^= rnd << 5; rnd >>>= 0; return rnd / 4294967296; };
    const found = [];
    const wrap = a => a - 2 * Math.PI * Math.round(a / (2 * Math.PI));
    const same = (a, b) => a.every((v, i) => Math.abs(D.revolute[i] ? wrap(v - b[i]) : v - b[i]) < 1e-5);
    const j = D.ik.freeJoint === null || D.ik.freeJoint === undefined ? -1 : D.ik.freeJoint;
    const held = j < 0 ? null : (opts.free !== undefined ? opts.free : q[j]);
    api.held = j < 0 ? null : { joint: j, value: held };
    for (let r = 0; r <= opts.restarts; r++) {
      const start = r === 0 ? q.slice() : D.range.map(([a, b]) => a + (b - a) * rand());
      if (j >= 0) start[j] = held;
      const res = dls(G, start, opts.maxIter, [0, 1, 2, 3, 4, 5], j);
      const check = poseError(fkAll(res.q).frames[m], G);
      const ok = res.q.every((v, i) => v >= lo[i] && v <= hi[i]) && check.pos <= D.ik.tolPos * D.lengthScale && check.rot <= D.ik.tolRot;
      if (ok && !found.some(f => same(f.q, res.q))) found.push({ q: res.q, positionError: check.pos, rotationError: check.rot });
    }
    return found;
  };
  function listSolutions(G) {
    const sel = $("kc-ik-branch"), sols = api.solveAll(G);
    api.solutions = sols;
    sel.innerHTML = "";
    sols.forEach((s, k) => {
      const o = document.createElement("option"); o.value = String(k);
      o.textContent = (k + 1) + ": (" + s.q.map((v, i) => D.revolute[i] ? (v * DEG).toFixed(1) + "\u00b0" : v.toFixed(3)).join(", ") + ")";
      sel.append(o);
    });
    $("kc-ik-branches").hidden = sols.length < 2;
    const h = api.held;
    $("kc-ik-count").textContent = sols.length + " solutions found" + (h ? " (" + D.jointNames[h.joint] + " = " +
      (D.revolute[h.joint] ? (h.value * DEG).toFixed(1) + "\u00b0" : h.value.toFixed(3) + " " + D.unit) + " held)" : "");
  }
  $("kc-ik-branch").addEventListener("change", () => { const s = api.solutions[parseInt($("kc-ik-branch").value, 10)]; if (s) api.setQ(s.q); });

  // drag the tool's handle (the translucent ball): the arm follows through position-only IK from where it is
  const canvas = viewer.renderer.domElement;
  const ray = new THREE.Raycaster();
  let dragging = null;
  const ndc = ev => { const r = canvas.getBoundingClientRect(); return new THREE.Vector2((ev.clientX - r.left) / r.width * 2 - 1, -(ev.clientY - r.top) / r.height * 2 + 1); };
  canvas.addEventListener("pointerdown", ev => {
    root.updateMatrixWorld(true);
    ray.setFromCamera(ndc(ev), viewer.camera);
    const hit = ray.intersectObject(handle, false);
    if (!hit.length) return;
    ev.stopPropagation(); ev.preventDefault();
    viewer.controls.enabled = false;           // no orbiting while the tool is dragged
    // drag in the plane through the tool origin facing the camera, keeping where on the ball it was grabbed
    const normal = new THREE.Vector3(); viewer.camera.getWorldDirection(normal);
    const centre = handle.getWorldPosition(new THREE.Vector3());
    const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(normal, centre);
    const grab = new THREE.Vector3();
    if (!ray.ray.intersectPlane(plane, grab)) return;
    dragging = { plane: plane, offset: grab.sub(centre), T: fk.frames[m].slice() };
    canvas.setPointerCapture(ev.pointerId);
  });
  canvas.addEventListener("pointermove", ev => {
    if (!dragging) return;
    ray.setFromCamera(ndc(ev), viewer.camera);
    const p = new THREE.Vector3();
    if (!ray.ray.intersectPlane(dragging.plane, p)) return;
    root.worldToLocal(p.sub(dragging.offset));
    const G = dragging.T.slice(); G[3] = p.x; G[7] = p.y; G[11] = p.z;
    goToPose(G, { positionOnly: true, restarts: 0, maxIter: 60 });
  });
  const endDrag = () => { if (dragging) { dragging = null; viewer.controls.enabled = true; } };
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);
  api.toolScreen = function () {                // client (CSS pixel) coordinates of the tool's origin
    root.updateMatrixWorld(true);
    const o = origin(fk.frames[m]), v = new THREE.Vector3(o[0], o[1], o[2]).applyMatrix4(root.matrixWorld).project(viewer.camera);
    const r = canvas.getBoundingClientRect();
    return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
  };
  $("kc-ik-here").addEventListener("click", fillTarget);
  $("kc-ik-solve").addEventListener("click", () => {
    const v = ikFields.map(f => parseFloat(f.value));
    if (v.some(x => !Number.isFinite(x))) { $("kc-ik-status").className = "kc-fail"; $("kc-ik-status").textContent = "enter six numbers"; return; }
    api.goTo(v.slice(0, 3), v.slice(3));
  });

  // -- public API (window.kinchain) ----------------------------------------------------------------------
  api.setQ = function (values) {
    if (!Array.isArray(values) && !(values && values.length !== undefined)) throw new TypeError("setQ needs an array of " + n + " numbers");
    if (values.length !== n) throw new RangeError("setQ needs " + n + " joint values; got " + values.length);
    const t0 = performance.now();
    q = Array.from(values, Number); update(true);
    api.lastUpdateMs = performance.now() - t0;
  };
  api.getQ = () => q.slice();
  api.toolPose = () => fk.frames[m].slice();
  api.fkAll = qq => fkAll(qq || q).frames.map(T => T.slice());
  api.formatMatrix = formatMatrix;
  api.viewer = viewer;               // the meshcat Viewer, for embedding (its scene is z-up; ours is under /kinchain)
  api.visualPoses = () => visuals.map(v => { const e = v.holder.matrix.elements; return [0, 1, 2, 3].flatMap(i => [e[i], e[4 + i], e[8 + i], e[12 + i]]); });
  api.visualVertexCounts = () => visuals.map(v => v.holder.children[0].geometry.attributes.position.count);

  // camera: look at the arm (frame origins at the start, the trajectory's path) from azimuth -60, elevation 30 deg
  // (extra: more points to keep in view, e.g. a scene's obstacles)
  function frameCamera(extra) {
    const pts = fk.frames.map(origin).concat(fk.joints.map(origin), pathPoints,
      visuals.map(v => origin(mul(fk.frames[v.data.frame], v.data.T))), extra || []);
    const lo3 = [0, 1, 2].map(k => Math.min(...pts.map(p => p[k]))), hi3 = [0, 1, 2].map(k => Math.max(...pts.map(p => p[k])));
    floor.position.z = Math.min(0, lo3[2]);
    const c = [0, 1, 2].map(k => (lo3[k] + hi3[k]) / 2 / L);
    const r = Math.max(Math.hypot(hi3[0] - lo3[0], hi3[1] - lo3[1], hi3[2] - lo3[2]) / 2 / L, 0.3);
    viewer.camera.fov = 40;
    const el = 25 / DEG, az = -60 / DEG, dist = 1.4 * r / Math.sin(viewer.camera.fov / 2 / DEG);
    const eye = [c[0] + dist * Math.cos(el) * Math.cos(az), c[1] + dist * Math.cos(el) * Math.sin(az), c[2] + dist * Math.sin(el)];
    // the camera lives in three.js' y-up frame: (x, y, z) z-up -> (x, z, -y)
    viewer.camera.position.set(eye[0], eye[2], -eye[1]);
    viewer.controls.target.set(c[0], c[2], -c[1]);
    viewer.camera.near = 0.01 * r; viewer.camera.far = 100 * r; viewer.camera.updateProjectionMatrix();
    viewer.controls.update();
  }
  frameCamera();

  // what the page's other scripts (scene.js) build on; not a public API
  api._ext = { D: D, THREE: THREE, root: root, viewer: viewer, material: material, setMatrix: setMatrix, mul: mul,
    fkAll: fkAll, shapeGeometry: shapeGeometry, visuals: visuals, L: L, updateHooks: updateHooks, frameCamera: frameCamera,
    refresh: () => update(false) };
  update(true);
  api.readyMs = performance.now();
  api.ready = true;
  document.body.dataset.ready = "true";
})();
