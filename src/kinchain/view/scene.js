// kinchain view, the collision scene (view.html(robot, scene=...)): obstacles, the robot's collision
// geometry and its sphere model drawn, and the sphere model checked in the page as the sliders move.
// The check mirrors kinchain.collision's sphere kernel (collision/_kernels.py, `scan`) on the same data
// (the scene's kernel model): a robot sphere collides with an obstacle when the distance from its centre
// to the solid is at most its radius; two links collide when two of their spheres overlap; only the pairs
// the scene checks. Links in collision are drawn red. Nothing is asked of Python.
(function () {
  "use strict";
  const api = window.kinchain, X = api && api._ext;
  if (!X || !X.D.scene) return;
  const S = X.D.scene, THREE = X.THREE, root = X.root, L = X.L;
  const nl = S.links.length, ns = S.spheres.length, nk = S.obs.length;
  const tval = (function () {            // the distance tables' values: float64, little-endian, base64
    const bin = atob(S.tval || ""), bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float64Array(bytes.buffer);
  })();
  const $ = id => document.getElementById(id);

  // -- the check (pure functions of the link frames) -----------------------------------------------------
  // distance from point p to the solid of obstacle row ob (0 inside): collision/_kernels.obstacle_distance
  function obstacleDistance(ob, x, y, z) {
    const dx = x - ob[1], dy = y - ob[2], dz = z - ob[3];
    const lx = ob[4] * dx + ob[7] * dy + ob[10] * dz, ly = ob[5] * dx + ob[8] * dy + ob[11] * dz,
      lz = ob[6] * dx + ob[9] * dy + ob[12] * dz;
    const kind = ob[0];
    if (kind === 0) return Math.max(Math.sqrt(lx * lx + ly * ly + lz * lz) - ob[13], 0);
    if (kind === 1) {
      const ex = Math.max(Math.abs(lx) - ob[13], 0), ey = Math.max(Math.abs(ly) - ob[14], 0), ez = Math.max(Math.abs(lz) - ob[15], 0);
      return Math.sqrt(ex * ex + ey * ey + ez * ez);
    }
    let er = Math.sqrt(lx * lx + ly * ly);
    const ez = Math.max(Math.abs(lz) - ob[14], 0);
    if (kind === 2) { er = Math.max(er - ob[13], 0); return Math.sqrt(er * er + ez * ez); }
    return Math.max(Math.sqrt(er * er + ez * ez) - ob[13], 0);          // capsule
  }
  // distance-table pairs (links one or two joints apart): the nearest node's exact distance minus the
  // Lipschitz bound of the step to it; a hit when that is at most the needed distance (_kernels.table_hit).
  // Returns that difference (<= 0: collision).
  function tableMargin(rec, qq) {
    const j1 = rec[0], j2 = rec[1], n1 = rec[4], n2 = rec[8];
    let i1 = 0, d1 = 0;
    if (n1 > 1) {
      const x = (qq[j1] - rec[2]) / rec[3];
      i1 = Math.min(Math.max(Math.floor(x + 0.5), 0), n1 - 1);
      d1 = Math.abs(qq[j1] - (rec[2] + i1 * rec[3]));
    }
    const x2 = (qq[j2] - rec[6]) / rec[7];
    const i2 = n2 > 1 ? Math.min(Math.max(Math.floor(x2 + 0.5), 0), n2 - 1) : 0;
    const d2 = Math.abs(qq[j2] - (rec[6] + i2 * rec[7]));
    return tval[rec[11] + i1 * n2 + i2] - rec[5] * d1 - rec[9] * d2 - rec[10];
  }
  function centres(frames) {                 // world centres of every robot sphere, (ns * 3)
    const W = new Float64Array(3 * ns);
    for (let l = 0; l < nl; l++) {
      const F = frames[S.linkFrame[l]];
      for (let s = S.lstart[l]; s < S.lstart[l + 1]; s++) {
        const c = S.spheres[s];
        W[3 * s] = F[0] * c[0] + F[1] * c[1] + F[2] * c[2] + F[3];
        W[3 * s + 1] = F[4] * c[0] + F[5] * c[1] + F[6] * c[2] + F[7];
        W[3 * s + 2] = F[8] * c[0] + F[9] * c[1] + F[10] * c[2] + F[11];
      }
    }
    return W;
  }
  // {free, pairs: [[a, b], ...] (link, link) and (link, obstacle), links: Set, obstacles: Set, margin}
  // margin: the smallest (distance - radius sum) over every checked sphere test (< 0 somewhere = collision)
  function check(frames, qq) {
    const W = centres(frames);
    const pairs = [], links = new Set(), obstacles = new Set(), seen = new Set();
    let margin = Infinity;
    for (let l = 0; l < nl; l++) {
      for (let k = 0; k < nk; k++) {
        if (!S.lomask[l][k]) continue;
        const ob = S.obs[k];
        for (let s = S.lstart[l]; s < S.lstart[l + 1]; s++) {
          const d = obstacleDistance(ob, W[3 * s], W[3 * s + 1], W[3 * s + 2]) - S.spheres[s][3];
          if (d < margin) margin = d;
          if (d <= 0) {
            const key = S.links[l] + "\u0000" + S.obsName[k];
            if (!seen.has(key)) { seen.add(key); pairs.push([S.links[l], S.obsName[k]]); }
            links.add(S.links[l]); obstacles.add(S.obsName[k]);
          }
        }
      }
    }
    S.pairs.forEach(([a, b], p) => {
      if (S.ptab[p] >= 0) {
        const d = tableMargin(S.trec[S.ptab[p]], qq);
        if (d < margin) margin = d;
        if (d <= 0) { pairs.push([S.links[a], S.links[b]]); links.add(S.links[a]); links.add(S.links[b]); }
        return;
      }
      let hit = false;
      for (let i = S.lstart[a]; i < S.lstart[a + 1]; i++) {
        for (let j = S.lstart[b]; j < S.lstart[b + 1]; j++) {
          const dx = W[3 * i] - W[3 * j], dy = W[3 * i + 1] - W[3 * j + 1], dz = W[3 * i + 2] - W[3 * j + 2];
          const rr = S.spheres[i][3] + S.spheres[j][3], d2 = dx * dx + dy * dy + dz * dz;
          const d = Math.sqrt(d2) - rr;
          if (d < margin) margin = d;
          if (d2 <= rr * rr) hit = true;
        }
      }
      if (hit) { pairs.push([S.links[a], S.links[b]]); links.add(S.links[a]); links.add(S.links[b]); }
    });
    return { free: pairs.length === 0, pairs: pairs, links: links, obstacles: obstacles, margin: margin, W: W };
  }
  const verdict = qq => check(X.fkAll(qq).frames, qq);

  // -- drawing ------------------------------------------------------------------------------------------------
  const RED = X.material(0xe01010, { transparent: true, opacity: 0.85 });
  const MAT = {
    obstacle: X.material(0x8a8f99, { transparent: true, opacity: 0.75 }),
    obstacleHit: X.material(0xff5050, { transparent: true, opacity: 0.8 }),
    collision: X.material(0x3070d0, { transparent: true, opacity: 0.45 }),
    sphere: X.material(0x30b050, { transparent: true, opacity: 0.35 }),
    cover: X.material(0x8a8f99, { transparent: true, opacity: 0.25 }),
  };
  const unitSphere = new THREE.SphereGeometry(1, 20, 12);
  function placed(geom, pre, T, mat) {          // a mesh at T (row-major 4x4) after its own `pre`
    const obj = new THREE.Mesh(geom, mat);
    obj.matrixAutoUpdate = false; obj.matrix.copy(pre);
    const holder = new THREE.Group(); holder.add(obj);
    X.setMatrix(holder, T);
    return holder;
  }
  const rowPose = ob => [ob[4], ob[5], ob[6], ob[1], ob[7], ob[8], ob[9], ob[2], ob[10], ob[11], ob[12], ob[3], 0, 0, 0, 1];
  function rowShape(ob) {                        // the solid a kernel row describes
    const pre = new THREE.Matrix4();
    if (ob[0] === 0) return { geom: new THREE.SphereGeometry(ob[13], 24, 12), pre: pre };
    if (ob[0] === 1) return { geom: new THREE.BoxGeometry(2 * ob[13], 2 * ob[14], 2 * ob[15]), pre: pre };
    pre.makeRotationX(Math.PI / 2);
    if (ob[0] === 2) return { geom: new THREE.CylinderGeometry(ob[13], ob[13], 2 * ob[14], 32), pre: pre };
    return X.shapeGeometry({ geometry: "capsule", size: [ob[13], 2 * ob[14]] }) || { geom: unitSphere, pre: pre };
  }
  // obstacles: primitives from their kernel rows (what is checked), meshes from their triangles (their
  // sphere cover shows with the sphere model), point clouds as their spheres
  const obstacleGroup = new THREE.Group(); root.add(obstacleGroup);
  const coverGroup = new THREE.Group(); coverGroup.visible = false; root.add(coverGroup);
  const obstacleParts = {};                    // name -> [THREE.Mesh]
  for (const o of S.drawn) {
    const parts = obstacleParts[o.name] = [];
    const add = (holder, group) => { group.add(holder); parts.push(holder.children[0]); };
    if (o.type === "mesh" && o.triangles) {
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.Float32BufferAttribute(o.triangles, 3));
      g.computeVertexNormals();
      add(placed(g, new THREE.Matrix4(), o.pose, MAT.obstacle), obstacleGroup);
      for (const k of o.rows) { const sh = rowShape(S.obs[k]); add(placed(sh.geom, sh.pre, rowPose(S.obs[k]), MAT.cover), coverGroup); }
    } else {
      for (const k of o.rows) { const sh = rowShape(S.obs[k]); add(placed(sh.geom, sh.pre, rowPose(S.obs[k]), MAT.obstacle), obstacleGroup); }
    }
  }
  // the robot's collision geometry (robot.collisions), posed like the visuals
  const collisionGroup = new THREE.Group(); collisionGroup.visible = false; root.add(collisionGroup);
  const collisionParts = [];
  for (const c of S.collisions) {
    const sh = X.shapeGeometry(c);
    if (!sh) continue;
    const holder = placed(sh.geom, sh.pre, c.T, MAT.collision);
    collisionGroup.add(holder);
    collisionParts.push({ data: c, holder: holder });
  }
  // the sphere model (radii with the scene's padding), one mesh per sphere
  const sphereGroup = new THREE.Group(); sphereGroup.visible = false; root.add(sphereGroup);
  const sphereMeshes = [], sphereLink = new Array(ns);
  for (let l = 0; l < nl; l++) {
    for (let s = S.lstart[l]; s < S.lstart[l + 1]; s++) {
      const obj = new THREE.Mesh(unitSphere, MAT.sphere);
      obj.scale.setScalar(S.spheres[s][3]);
      sphereGroup.add(obj); sphereMeshes.push(obj); sphereLink[s] = S.links[l];
    }
  }
  const visualMaterial = new Map(X.visuals.map(v => [v, v.holder.children[0].material]));

  let last = null;
  function paint(fk, qq) {
    const res = check(fk.frames, qq);
    last = res;
    for (const v of X.visuals) v.holder.children[0].material = res.links.has(v.data.link) ? RED : visualMaterial.get(v);
    for (const c of collisionParts) {
      X.setMatrix(c.holder, X.mul(fk.frames[c.data.frame], c.data.T));
      c.holder.children[0].material = res.links.has(c.data.link) ? RED : MAT.collision;
    }
    for (let s = 0; s < ns; s++) {
      sphereMeshes[s].position.set(res.W[3 * s], res.W[3 * s + 1], res.W[3 * s + 2]);
      sphereMeshes[s].material = res.links.has(sphereLink[s]) ? RED : MAT.sphere;
    }
    for (const [name, parts] of Object.entries(obstacleParts)) {
      const hit = res.obstacles.has(name);
      for (const p of parts) if (p.material !== MAT.cover) p.material = hit ? MAT.obstacleHit : MAT.obstacle;
    }
    const st = $("kc-collide-status");
    st.className = res.free ? "kc-ok" : "kc-fail";
    st.textContent = res.free ? "free (sphere model)" :
      "in collision (sphere model): " + res.pairs.map(p => p[0] + " \u2013 " + p[1]).join(", ");
  }

  // a trajectory: its frames in collision (sphere model), marked on the tool's path by red balls
  const traj = X.D.trajectory;
  const trajHits = traj ? traj.q.map((row, k) => (verdict(row).free ? -1 : k)).filter(k => k >= 0) : [];
  if (trajHits.length) {
    const g = new THREE.Group(), ball = new THREE.SphereGeometry(0.012 * L, 12, 8);
    for (const k of trajHits) {
      const F = X.fkAll(traj.q[k]).frames, T = F[F.length - 1];
      const b = new THREE.Mesh(ball, RED); b.position.set(T[3], T[7], T[11]); g.add(b);
    }
    root.add(g);
  }

  // -- panel ----------------------------------------------------------------------------------------------------
  $("kc-scene-box").hidden = false;
  $("kc-scene-info").textContent = S.drawn.length + " obstacle(s), " + nl + " link(s) with " + ns +
    " sphere(s)" + (S.padding ? ", padding " + S.padding + " " + X.D.unit : "") + ", " + S.pairs.length + " self pair(s) checked" +
    (traj ? "; trajectory: " + (trajHits.length ? trajHits.length + " of " + traj.q.length + " frames in collision (red on the path)"
      : "free at all " + traj.q.length + " frames") : "");
  const boxes = { "kc-show-obstacles": [obstacleGroup], "kc-show-collision": [collisionGroup], "kc-show-spheres": [sphereGroup, coverGroup] };
  for (const [id, groups] of Object.entries(boxes)) {
    const box = $(id);
    box.checked = groups[0].visible;
    box.addEventListener("change", () => { groups.forEach(g => { g.visible = box.checked; }); X.viewer.set_dirty(); X.viewer.render(); });
  }
  if (!collisionParts.length) $("kc-show-collision").parentElement.hidden = true;

  // -- API (window.kinchain) ------------------------------------------------------------------------------------
  const asQ = qq => (qq === undefined ? api.getQ() : Array.from(qq, Number));
  api.inCollision = qq => !verdict(asQ(qq)).free;
  api.inCollisionBatch = Q => Q.map(qq => !verdict(qq).free);
  api.collisionMarginBatch = Q => Q.map(qq => verdict(qq).margin);
  api.collidingPairs = qq => verdict(asQ(qq)).pairs;
  api.collidingLinks = () => (last ? Array.from(last.links) : []);
  api.redLinks = () => X.visuals.filter(v => v.holder.children[0].material === RED).map(v => v.data.link)
    .concat(collisionParts.filter(c => c.holder.children[0].material === RED).map(c => c.data.link));
  api.trajectoryCollisions = () => trajHits.slice();
  api.sceneLayers = () => ({ obstacles: obstacleGroup.visible, collision: collisionGroup.visible,
    spheres: sphereGroup.visible });
  api.sceneInfo = { links: S.links.slice(), obstacles: S.drawn.map(o => o.name), spheres: ns, pairs: S.pairs.length,
    collisionShapes: collisionParts.length };
  // the camera frames the obstacles too: the centre of each row and its extent along the axes
  const extent = ob => (ob[0] === 1 ? Math.hypot(ob[13], ob[14], ob[15]) : ob[13] + (ob[0] >= 2 ? ob[14] : 0));
  X.frameCamera(S.obs.flatMap(ob => [-1, 1].map(s => [ob[1] + s * extent(ob), ob[2] + s * extent(ob), ob[3] + s * extent(ob)])));
  X.updateHooks.push(paint);
  X.refresh();
  api.sceneReady = true;
})();
