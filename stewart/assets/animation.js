// The animation page of a stewart run: draws the scene's bodies, joints, cables and actuators with
// three.js (the global THREE of vendor/three.min.js) from the data the app embeds, plays the
// trajectory, and exposes `window.stewartAnimation` for tests.
//
// Data format 1, the JSON in <script id="stewart-data">. Lengths in m, angles in rad, forces in N;
// points in their body's frame (origin at the centre of mass), `body: null` is the fixed world.
//   format    1
//   title     the heading: scene and run
//   magnify   the default magnification of displacements about the initial pose (1 = true scale)
//   bodies    [{name, position: [3] initial centre of mass, rotation: [3] initial rotation vector,
//              shape: {box: {min: [3], max: [3]}} (opposite corners)
//                     | {cylinder: {from: [3], to: [3], radius}} | {sphere: {radius}}}]
//   joints    [{name, body, point: [3]}]                   small markers
//   lines     [{name, kind: "cable" | "spring" | "actuator", a: {body, point}, b: {body, point},
//              bodies: [..]}]   `bodies` (optional): the bodies that carry an actuator (a leg's
//              parts), coloured by its force instead of a line being drawn
//   wind      {body} or null                                the wind force, at that body's centre
//   ideal     {body, position: [3], rotation: [3]} or null  a controlled body's ideal pose (ghost)
//   base      body index or null                            whose displacement the readout shows
//   frames    {count, stride, data}: `data` is base64 of little-endian float32, `count` rows of
//             `stride` numbers: t (s, increasing); per body dx dy dz (position − initial) and
//             wx wy wz (rotation vector of A(t) A(0)ᵀ); per line its force (cables and springs:
//             tension, 0 when a cable is slack; actuators: positive pushes the points apart); then
//             the wind force fx fy fz when `wind` is not null
//   events    [{t, label}]                                  marked on the time slider
"use strict";

function start(data) {
  if (data.format !== 1) throw new Error(`data format ${data.format}, this page reads format 1`);
  const frames = decodeFrames(data);
  const ranges = forceRanges(data, frames);
  const view = buildView(data, frames, ranges);
  const player = buildPlayer(data, frames, ranges, view);
  window.stewartAnimation = player.hook;
}

// ---- frames ----

/** The frame table: `rows` (Float32Array, count × stride), the times and the column offsets. */
function decodeFrames(data) {
  const { count, stride } = data.frames;
  const expected = 1 + 6 * data.bodies.length + data.lines.length + (data.wind ? 3 : 0);
  if (stride !== expected) throw new Error(`frames have ${stride} columns, the scene needs ${expected}`);
  const bytes = Uint8Array.from(atob(data.frames.data), (c) => c.charCodeAt(0));
  if (bytes.length !== 4 * count * stride) {
    throw new Error(`frames hold ${bytes.length} bytes, ${count} rows need ${4 * count * stride}`);
  }
  if (count < 1) throw new Error("the run has no frames");
  const view = new DataView(bytes.buffer);
  const rows = new Float32Array(count * stride);
  for (let i = 0; i < rows.length; i++) rows[i] = view.getFloat32(4 * i, true);
  const times = new Float64Array(count);
  for (let k = 0; k < count; k++) times[k] = rows[k * stride];
  const lineColumn = 1 + 6 * data.bodies.length;
  return { rows, times, count, stride, lineColumn, windColumn: lineColumn + data.lines.length };
}

/** The row at time `t`, linearly interpolated between the two frames around it (clamped). */
function sampleAt(frames, t, out) {
  const { rows, times, count, stride } = frames;
  let lo = 0;
  let hi = count - 1;
  if (t <= times[0]) hi = 0;
  else if (t >= times[hi]) lo = hi;
  else {
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (times[mid] <= t) lo = mid;
      else hi = mid;
    }
  }
  const s = hi === lo ? 0 : (t - times[lo]) / (times[hi] - times[lo]);
  for (let c = 0; c < stride; c++) {
    const a = rows[lo * stride + c];
    out[c] = a + s * (rows[hi * stride + c] - a);
  }
  out[0] = t;
  return out;
}

/**
 * The run's force ranges, which the colour scales span: actuators {min, max}, cables and springs
 * {min, max}, and the largest wind force.
 */
function forceRanges(data, frames) {
  const columns = (actuators) => data.lines.flatMap((line, l) =>
    (line.kind === "actuator") === actuators ? [frames.lineColumn + l] : []);
  return {
    actuator: columnRange(frames, columns(true)),
    cable: columnRange(frames, columns(false)),
    wind: data.wind ? maxNorm(frames, frames.windColumn) : 0,
  };
}

/** The smallest and largest value of the given columns over all frames. */
function columnRange(frames, columns) {
  let min = Infinity;
  let max = -Infinity;
  for (let k = 0; k < frames.count; k++) {
    for (const c of columns) {
      const v = frames.rows[k * frames.stride + c];
      if (v < min) min = v;
      if (v > max) max = v;
    }
  }
  return { min, max };
}

// ---- poses ----

const V = (a) => new THREE.Vector3(a[0], a[1], a[2]);

/** The unit quaternion of rotation vector `w` (axis × angle, rad). */
function quaternionOf(w) {
  const angle = Math.hypot(w[0], w[1], w[2]);
  if (angle < 1e-12) return new THREE.Quaternion();
  return new THREE.Quaternion().setFromAxisAngle(
    new THREE.Vector3(w[0] / angle, w[1] / angle, w[2] / angle), angle);
}

/** The rotation vector (axis × angle, angle in [0, π]) of unit quaternion `q`. */
function rotationVectorOf(q) {
  const sign = q.w < 0 ? -1 : 1;
  const s = Math.hypot(q.x, q.y, q.z);
  if (s < 1e-15) return [0, 0, 0];
  const angle = 2 * Math.atan2(s, sign * q.w);
  return [sign * q.x * angle / s, sign * q.y * angle / s, sign * q.z * angle / s];
}

/**
 * The pose of body `i` in `row`: its displacement and rotation about the initial pose multiplied
 * by `k` (1 = true pose), as {position, quaternion}.
 */
function poseOf(body, i, row, k) {
  const c = 1 + 6 * i;
  const position = V(body.position).add(new THREE.Vector3(row[c], row[c + 1], row[c + 2]).multiplyScalar(k));
  const turn = quaternionOf([k * row[c + 3], k * row[c + 4], k * row[c + 5]]);
  return { position, quaternion: turn.multiply(quaternionOf(body.rotation)) };
}

/** A pose about `body`'s initial pose, magnified by `k`, of a pose given absolutely. */
function magnifiedPose(body, position, rotation, k) {
  const r0 = V(body.position);
  const q0 = quaternionOf(body.rotation);
  const turn = quaternionOf(rotation).multiply(q0.clone().invert());
  const w = rotationVectorOf(turn).map((x) => k * x);
  return {
    position: V(position).sub(r0).multiplyScalar(k).add(r0),
    quaternion: quaternionOf(w).multiply(q0),
  };
}

// ---- colours ----

const CABLE_COLOURS = ["#a1d99b", "#31a354", "#00441b"];
const ACTUATOR_COLOURS = ["#0d0887", "#7e03a8", "#cc4778", "#f89540", "#e8c500"];
const SLACK_COLOUR = "#9aa0a6";
const GHOST_COLOUR = "#2e8b57";
const WIND_COLOUR = "#1f77b4";

/** The colour at `s` in [0, 1] along the stops (hex strings), linearly in RGB. */
function gradient(stops, s) {
  const x = Math.min(Math.max(s, 0), 1) * (stops.length - 1);
  const i = Math.min(Math.floor(x), stops.length - 2);
  return new THREE.Color(stops[i]).lerp(new THREE.Color(stops[i + 1]), x - i);
}

/** The unit for forces up to `largest` (N): N, kN or MN, and a formatter with 3 significant digits. */
function forceUnit(largest) {
  const [unit, scale] = largest >= 1e6 ? ["MN", 1e6] : largest >= 1e3 ? ["kN", 1e3] : ["N", 1];
  return { unit, format: (f) => Number((f / scale).toPrecision(3)).toString() };
}

// ---- the 3D view ----

/** The three.js scene: meshes per body, joint markers, lines, the wind arrow and the ghost. */
function buildView(data, frames, ranges) {
  const container = document.getElementById("view");
  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  container.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color("#f4f5f7");
  scene.add(new THREE.HemisphereLight("#ffffff", "#8a8f99", 1.6));
  const sun = new THREE.DirectionalLight("#ffffff", 1.8);
  sun.position.set(0.4, -0.6, 1);
  scene.add(sun);

  // Bodies: a group per body (set to its pose every frame) holding its shape in the body frame.
  const bodies = data.bodies.map((body, i) => {
    const group = new THREE.Group();
    group.name = body.name;
    const colour = i === data.base ? "#c9d1dc" : data.ideal && i === data.ideal.body ? "#7f98b3" : "#a9b4c2";
    const material = new THREE.MeshLambertMaterial({ color: colour });
    group.add(outlinedShape(body.shape, material, "#4a5262"));
    scene.add(group);
    return { group, material };
  });

  // The size of the mechanism, from its bodies at the initial pose: it frames the camera and
  // scales the markers and the wind arrow. Cables run to anchors far outside it.
  bodies.forEach((b, i) => setPose(b.group, poseOf(data.bodies[i], i, new Float32Array(frames.stride), 1)));
  scene.updateMatrixWorld();
  const box = new THREE.Box3();
  bodies.forEach((b) => box.expandByObject(b.group));
  const size = Math.max(box.getSize(new THREE.Vector3()).length(), 1e-3);
  const centre = box.getCenter(new THREE.Vector3());

  const markerGeometry = new THREE.SphereGeometry(0.008 * size, 12, 8);
  const markerMaterial = new THREE.MeshLambertMaterial({ color: "#1d2230" });
  const joints = data.joints.map((joint) => {
    const marker = new THREE.Mesh(markerGeometry, markerMaterial);
    marker.name = joint.name;
    scene.add(marker);
    return marker;
  });

  const lines = data.lines.map((line) => {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(6), 3));
    const solid = new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: CABLE_COLOURS[1] }));
    const dashed = new THREE.Line(geometry, new THREE.LineDashedMaterial({
      color: SLACK_COLOUR, dashSize: 0.02 * size, gapSize: 0.02 * size }));
    const drawn = !(line.bodies && line.bodies.length);
    if (drawn) scene.add(solid, dashed);
    return { solid, dashed, drawn };
  });

  let wind = null;
  if (data.wind) {
    wind = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 1, WIND_COLOUR,
      0.06 * size, 0.03 * size);
    scene.add(wind);
  }

  let ghost = null;
  if (data.ideal) {
    // A translucent copy of the body's shape with green outlines.
    const material = new THREE.MeshBasicMaterial({ color: GHOST_COLOUR, transparent: true,
      opacity: 0.2, depthWrite: false });
    ghost = outlinedShape(data.bodies[data.ideal.body].shape, material, GHOST_COLOUR);
    ghost.name = "ideal pose";
    scene.add(ghost);
  }

  // A faint floor grid below the mechanism, for depth.
  const grid = new THREE.GridHelper(1.5 * size, 15, "#c3c8d1", "#e2e5ea");
  grid.rotation.x = Math.PI / 2;
  grid.position.set(centre.x, centre.y, box.min.z - 0.15 * size);
  scene.add(grid);

  const camera = new THREE.PerspectiveCamera(40, 1, size / 200, size * 200);
  camera.up.set(0, 0, 1);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.copy(centre);


  function resize() {
    const w = container.clientWidth;
    const h = container.clientHeight;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = w + "px";
    renderer.domElement.style.height = h + "px";
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
  window.addEventListener("resize", resize);
  resize();

  /** Puts the camera on one of the preset directions, looking at the mechanism's centre. */
  function look(direction) {
    const d = { front: [0, -1, 0], side: [1, 0, 0], top: [0, -1e-3, 1], start: [0.9, -1.5, 0.6] }[direction];
    // Far enough that a sphere around the mechanism fits the view's height.
    const distance = (0.55 * size) / Math.sin((camera.fov * Math.PI) / 360);
    camera.position.copy(centre).add(V(d).normalize().multiplyScalar(distance));
    controls.target.copy(centre);
    controls.update();
  }
  look("start");

  /** Draws the scene for `row` with magnification `k`. */
  function draw(row, k) {
    const worldPoint = (end) => {
      if (end.body === null) return V(end.point);
      return V(end.point).applyMatrix4(bodies[end.body].group.matrixWorld);
    };
    bodies.forEach((b, i) => setPose(b.group, poseOf(data.bodies[i], i, row, k)));
    scene.updateMatrixWorld();
    data.joints.forEach((joint, j) => joints[j].position.copy(worldPoint(joint)));
    data.lines.forEach((line, l) => {
      const force = row[frames.lineColumn + l];
      if (line.kind === "actuator") {
        const { min, max } = ranges.actuator;
        const s = (force - min) / (max - min || 1);
        const colour = gradient(ACTUATOR_COLOURS, s);
        (line.bodies || []).forEach((b) => bodies[b].material.color.copy(colour));
        lines[l].solid.material.color.copy(colour);
      } else {
        lines[l].solid.material.color.copy(gradient(CABLE_COLOURS, force / (ranges.cable.max || 1)));
      }
      if (!lines[l].drawn) return;
      const a = worldPoint(line.a);
      const b = worldPoint(line.b);
      const attribute = lines[l].solid.geometry.getAttribute("position");
      attribute.setXYZ(0, a.x, a.y, a.z);
      attribute.setXYZ(1, b.x, b.y, b.z);
      attribute.needsUpdate = true;
      const slack = line.kind === "cable" && force <= 0;
      lines[l].solid.visible = !slack;
      lines[l].dashed.visible = slack;
      if (slack) lines[l].dashed.computeLineDistances();
    });
    if (wind) {
      const f = new THREE.Vector3(row[frames.windColumn], row[frames.windColumn + 1], row[frames.windColumn + 2]);
      const length = f.length();
      wind.visible = length > 0;
      if (length > 0) {
        wind.position.copy(bodies[data.wind.body].group.position);
        wind.setDirection(f.clone().divideScalar(length));
        wind.setLength(0.35 * size * length / (ranges.wind || 1), 0.06 * size, 0.03 * size);
      }
    }
    if (ghost) {
      const ideal = data.ideal;
      setPose(ghost, magnifiedPose(data.bodies[ideal.body], ideal.position, ideal.rotation, k));
    }
    renderer.render(scene, camera);
  }

  return { draw, look, controls, bodies };
}

/** The largest norm of the 3-vectors in columns c, c + 1, c + 2 over all frames. */
function maxNorm(frames, c) {
  let max = 0;
  for (let k = 0; k < frames.count; k++) {
    const o = k * frames.stride + c;
    max = Math.max(max, Math.hypot(frames.rows[o], frames.rows[o + 1], frames.rows[o + 2]));
  }
  return max;
}

/** A mesh of `shape` (body frame) with `material`. */
function shapeMesh(shape, material) {
  if (shape.box) {
    const { min, max } = shape.box;
    const mesh = new THREE.Mesh(new THREE.BoxGeometry(max[0] - min[0], max[1] - min[1], max[2] - min[2]), material);
    mesh.position.copy(V(min).add(V(max)).multiplyScalar(0.5));
    return mesh;
  }
  if (shape.sphere) return new THREE.Mesh(new THREE.SphereGeometry(shape.sphere.radius, 24, 16), material);
  if (shape.cylinder) {
    const { from, to, radius } = shape.cylinder;
    const axis = V(to).sub(V(from));
    const mesh = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, axis.length(), 24), material);
    mesh.position.copy(V(from).add(V(to)).multiplyScalar(0.5));
    mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), axis.normalize());
    return mesh;
  }
  throw new Error(`unknown shape ${JSON.stringify(shape)}`);
}

/** A group of the mesh of `shape` and its outline (sharp edges) in `edgeColour`. */
function outlinedShape(shape, material, edgeColour) {
  const mesh = shapeMesh(shape, material);
  const edges = new THREE.LineSegments(new THREE.EdgesGeometry(mesh.geometry, 30),
    new THREE.LineBasicMaterial({ color: edgeColour }));
  edges.position.copy(mesh.position);
  edges.quaternion.copy(mesh.quaternion);
  const group = new THREE.Group();
  group.add(mesh, edges);
  return group;
}

function setPose(object, pose) {
  object.position.copy(pose.position);
  object.quaternion.copy(pose.quaternion);
}

// ---- playback, controls, readout ----

function buildPlayer(data, frames, ranges, view) {
  const t0 = frames.times[0];
  const t1 = frames.times[frames.count - 1];
  const row = new Float64Array(frames.stride);
  // `dirty`: something changed since the last drawing (time, magnification, camera, size).
  const state = { t: t0, playing: false, speed: 1, magnify: data.magnify, dirty: true };

  const $ = (id) => document.getElementById(id);
  document.title = data.title + " · stewart animation";
  $("heading").textContent = data.title;
  const slider = $("time");
  slider.min = t0;
  slider.max = t1;
  const magnify = $("magnify");
  magnify.value = state.magnify;

  // Events as ticks over the slider; their labels show on hover.
  for (const event of data.events) {
    const tick = document.createElement("span");
    tick.style.left = (100 * (event.t - t0)) / (t1 - t0 || 1) + "%";
    tick.title = `${event.t.toFixed(2)} s: ${event.label}`;
    $("events").appendChild(tick);
  }
  $("legend").innerHTML = legendHtml(data, ranges);

  function show() {
    state.dirty = false;
    sampleAt(frames, state.t, row);
    view.draw(row, state.magnify);
    slider.value = state.t;
    $("clock").textContent = `${state.t.toFixed(2)} / ${t1.toFixed(2)} s`;
    $("readout").innerHTML = readoutHtml(data, row, state.magnify, frames, ranges);
  }

  function setPlaying(playing) {
    if (playing && state.t >= t1) state.t = t0;
    state.playing = playing;
    $("play").textContent = playing ? "Pause" : "Play";
  }

  // One step per display frame: advance the time when playing, draw only when needed.
  let last = null;
  function tick(now) {
    if (state.playing && last !== null) {
      state.t = Math.min(state.t + ((now - last) / 1000) * state.speed, t1);
      if (state.t >= t1) setPlaying(false);
      state.dirty = true;
    }
    last = now;
    if (state.dirty) show();
    requestAnimationFrame(tick);
  }
  const redraw = () => { state.dirty = true; };
  view.controls.addEventListener("change", redraw);
  window.addEventListener("resize", redraw);

  $("play").addEventListener("click", () => setPlaying(!state.playing));
  slider.addEventListener("input", () => { state.t = Number(slider.value); redraw(); });
  $("speed").addEventListener("change", (e) => { state.speed = Number(e.target.value); });
  magnify.addEventListener("change", () => {
    const k = Number(magnify.value);
    if (k >= 1) state.magnify = k;
    magnify.value = state.magnify;
    redraw();
  });
  document.querySelectorAll("[data-view]").forEach((b) =>
    b.addEventListener("click", () => { view.look(b.dataset.view); redraw(); }));
  // Space plays or pauses, but for typing in a field or pressing a focused button.
  window.addEventListener("keydown", (e) => {
    const target = e.target;
    const own = target.tagName === "SELECT" || target.tagName === "BUTTON"
      || (target.tagName === "INPUT" && target.type !== "range");
    if (e.code !== "Space" || own) return;
    e.preventDefault(); // no scrolling
    setPlaying(!state.playing);
  });
  // A button clicked with the mouse gives the focus back, so that space then plays or pauses.
  document.querySelectorAll("button").forEach((b) => b.addEventListener("click", () => b.blur()));

  // A link can open the page at a time: animation.html#t=56.9
  const linked = /t=([0-9.]+)/.exec(location.hash);
  if (linked) state.t = Math.min(Math.max(Number(linked[1]), t0), t1);
  show();
  requestAnimationFrame(tick);

  // The hook for tests: pose(t) shows time t (paused) and returns each body's drawn pose.
  const hook = {
    duration: [t0, t1],
    frames: frames.count,
    setMagnify(k) {
      state.magnify = k;
      magnify.value = k;
      show();
    },
    pose(t) {
      setPlaying(false);
      state.t = Math.min(Math.max(t, t0), t1);
      show();
      const bodies = {};
      view.bodies.forEach((b, i) => {
        bodies[data.bodies[i].name] = {
          position: b.group.position.toArray(),
          rotation: rotationVectorOf(b.group.quaternion),
        };
      });
      return { t: state.t, magnify: state.magnify, bodies };
    },
  };
  return { hook };
}

/** The readout: time-independent labels with the true (unmagnified) values at `row`. */
function readoutHtml(data, row, k, frames, ranges) {
  const items = [["magnification", k === 1 ? "true scale" : `× ${k}`]];
  const truePose = (i) => poseOf(data.bodies[i], i, row, 1);
  if (data.ideal) {
    const ideal = data.ideal;
    const pose = truePose(ideal.body);
    const offset = pose.position.clone().sub(V(ideal.position));
    const turn = pose.quaternion.clone().multiply(quaternionOf(ideal.rotation).invert());
    const angle = Math.hypot(...rotationVectorOf(turn));
    items.push([`${data.bodies[ideal.body].name} error`,
      `${(1000 * offset.length()).toFixed(1)} mm, ${(angle * 180 / Math.PI).toFixed(3)}°`]);
  }
  if (data.base !== null && data.base !== undefined) {
    const c = 1 + 6 * data.base;
    const d = Math.hypot(row[c], row[c + 1], row[c + 2]);
    const angle = Math.hypot(row[c + 3], row[c + 4], row[c + 5]);
    items.push([`${data.bodies[data.base].name} displacement`,
      `${(1000 * d).toFixed(1)} mm, ${(angle * 180 / Math.PI).toFixed(3)}°`]);
  }
  if (data.wind) {
    const c = frames.windColumn;
    const { unit, format } = forceUnit(ranges.wind);
    items.push(["wind force", `${format(Math.hypot(row[c], row[c + 1], row[c + 2]))} ${unit}`]);
  }
  const slack = data.lines.filter((l, i) => l.kind === "cable" && row[frames.lineColumn + i] <= 0);
  if (data.lines.some((l) => l.kind === "cable")) {
    items.push(["slack cables", slack.length ? slack.map((l) => l.name).join(", ") : "none"]);
  }
  return items.map(([k, v]) => `<dt>${escapeHtml(k)}</dt><dd>${escapeHtml(v)}</dd>`).join("");
}

/** The legend: colour scales with the run's ranges, and the symbols. */
function legendHtml(data, ranges) {
  const bar = (stops) => `<div class="bar" style="background: linear-gradient(to right, ${stops.join(", ")})"></div>`;
  const ends = (a, b) => `<div class="ends"><span>${a}</span><span>${b}</span></div>`;
  const key = (style, label) => `<div class="key"><span class="swatch" style="${style}"></span>${label}</div>`;
  let html = "";
  if (data.lines.some((l) => l.kind === "actuator")) {
    const r = ranges.actuator;
    const { unit, format } = forceUnit(Math.max(-r.min, r.max));
    html += `<div class="title">actuator force, ${unit} (+ pushes apart)</div>${bar(ACTUATOR_COLOURS)}${ends(format(r.min), format(r.max))}`;
  }
  if (data.lines.some((l) => l.kind !== "actuator")) {
    const { unit, format } = forceUnit(ranges.cable.max);
    html += `<div class="title">cable and spring tension, ${unit}</div>${bar(CABLE_COLOURS)}${ends("0", format(ranges.cable.max))}`;
  }
  if (data.lines.some((l) => l.kind === "cable")) html += key(`border-top: 3px dashed ${SLACK_COLOUR}`, "slack cable");
  if (data.ideal) html += key(`border-top: 3px solid ${GHOST_COLOUR}`, `ideal pose of ${escapeHtml(data.bodies[data.ideal.body].name)}`);
  if (data.wind) {
    const { unit, format } = forceUnit(ranges.wind);
    html += key(`border-top: 3px solid ${WIND_COLOUR}`, `wind force (longest: ${format(ranges.wind)} ${unit})`);
  }
  return html;
}

function escapeHtml(s) {
  return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
}

// ---- start (last: every definition above is in place) ----

(function () {
  const data = JSON.parse(document.getElementById("stewart-data").textContent);
  try {
    start(data);
  } catch (error) {
    const box = document.getElementById("error");
    box.textContent = "The animation cannot be shown: " + error.message;
    box.style.display = "block";
    console.error(error);
  }
})();
