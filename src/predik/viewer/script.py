"""The page's own script and style: MeshCat does the 3-D scene, this the rest.

It starts MeshCat's viewer in its pane, hands it the packed scene commands, and on every
frame reads the animation's time (MeshCat's play/pause and time slider drive it) to move the
ghost path of the horizon, the executed path so far, the plots' time cursors and the status
line. The page's address may end with ``#t=SECONDS`` (go to that time, paused: a reproducible
screenshot) and ``&hide=robot`` (hide the robots: the empty scene a test compares against).
"""

STYLE = """
body { margin: 0; font-family: sans-serif; background: #fafafa; color: #222; }
header { padding: 6px 12px; font-size: 14px; border-bottom: 1px solid #ddd; }
header b { font-size: 15px; }
#predik-status { font-family: monospace; margin-left: 1em; }
#meshcat-pane { width: 100%; height: 62vh; overflow: hidden; position: relative; }
#predik-plots { position: relative; margin: 8px 12px; }
.predik-cursor { position: absolute; width: 0; border-left: 1px solid #d62728;
  pointer-events: none; }
.predik-legend span { margin-right: 1.2em; white-space: nowrap; }
.predik-legend i { display: inline-block; width: 1.6em; height: 0.35em; margin-right: 0.3em;
  vertical-align: middle; }
footer { margin: 8px 12px; font-size: 12px; color: #666; }
"""

SCRIPT = r"""
(function () {
  "use strict";
  function bytes(text) {
    const raw = atob(text);
    const out = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
    return out;
  }
  function floats(text, type) { const b = bytes(text); return new type(b.buffer); }
  const data = JSON.parse(document.getElementById("predik-data").textContent);
  const scene = JSON.parse(document.getElementById("predik-scene").textContent);
  const pane = document.getElementById("meshcat-pane");
  const viewer = new MeshCat.Viewer(pane);
  // MeshCat sizes its canvas to the window's height; the page gives it its pane.
  const resize = viewer.set_3d_pane_size.bind(viewer);
  viewer.set_3d_pane_size = (w, h) =>
    resize(w === undefined ? pane.offsetWidth : w, h === undefined ? pane.offsetHeight : h);
  viewer.set_3d_pane_size();
  for (const command of scene) viewer.handle_command_bytearray(bytes(command));
  // MeshCat's world is z up, three.js's y up; the camera's parent frame is three.js's world.
  const three = (v) => [v[0], v[2], -v[1]];
  viewer.camera.position.set(...three(data.camera.position));
  viewer.controls.target.set(...three(data.camera.target));
  viewer.controls.update();
  viewer.gui.open();  // the Animations panel: play, pause, the time slider
  const params = new URLSearchParams(window.location.hash.slice(1));
  const hidden = (params.get("hide") || "").split(",");
  for (const name of hidden) {  // a scene path such as Grid or predik/reference
    if (name && name !== "robot" && name !== "prediction") {
      viewer.set_property(name.split("/"), "visible", false);
    }
  }
  const runs = data.runs.map((run, r) => {
    if (hidden.includes("robot")) viewer.set_property(run.robot_path, "visible", false);
    return {
      run: run,
      time: floats(run.time, Float64Array),
      level: bytes(run.level),
      frames: run.frames,
      ghost: run.prediction === null ? null : floats(run.prediction, Float32Array),
    };
  });
  function ghostObject(run) {
    return viewer.scene_tree.find(run.run.prediction_path.concat(["<object>"])).object;
  }
  function frameAt(frames, sample) {
    let lo = 0, hi = frames.length - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (frames[mid] <= sample) lo = mid; else hi = mid - 1;
    }
    return lo;
  }
  const cursors = data.plot.columns.map((box) => {
    const line = document.createElement("div");
    line.className = "predik-cursor";
    line.style.top = (100 * (1 - box[3])) + "%";
    line.style.height = (100 * (box[3] - box[2])) + "%";
    document.getElementById("predik-plots").appendChild(line);
    return { line: line, box: box };
  });
  const status = document.getElementById("predik-status");
  let shown = null;
  function show(time) {
    if (time === shown) return;
    shown = time;
    const T = data.sample_time;
    const parts = [];
    for (const r of runs) {
      const samples = r.time.length;
      const sample = Math.max(0, Math.min(samples - 1, Math.round(time / T)));
      const cycle = Math.min(sample, samples - 2);
      if (r.ghost !== null) {
        const f = frameAt(r.frames, sample);
        const object = ghostObject(r);
        const size = r.run.prediction_points * 3;
        const chunk = r.ghost.subarray(f * size, (f + 1) * size);
        const ok = !Number.isNaN(chunk[0]);
        object.visible = ok && !hidden.includes("prediction");
        if (ok) {
          object.geometry.attributes.position.array.set(chunk);
          object.geometry.attributes.position.needsUpdate = true;
          object.geometry.computeBoundingSphere();
        }
      }
      // The executed path so far: its first sample + 1 points.
      const executed = viewer.scene_tree.find(r.run.executed_path.concat(["<object>"])).object;
      if (executed.geometry !== undefined) executed.geometry.setDrawRange(0, sample + 1);
      const level = cycle >= 0 ? data.levels[r.level[cycle]] : "-";
      parts.push((runs.length > 1 ? r.run.label + ": " : "") + "cycle " + cycle + " " + level);
    }
    status.textContent = "t = " + time.toFixed(3) + " s · " + parts.join(" · ");
    const [t0, t1] = data.plot.time_range;
    for (const c of cursors) {
      const x = c.box[0] + (c.box[1] - c.box[0]) * (time - t0) / (t1 - t0);
      c.line.style.left = (100 * x) + "%";
    }
    viewer.set_dirty();
  }
  function tick() {
    show(viewer.animator.time);
    requestAnimationFrame(tick);
  }
  if (params.has("t")) {
    const t = Math.max(0, Math.min(data.duration, parseFloat(params.get("t"))));
    viewer.animator.play();  // the mixer moves only the actions that play
    viewer.animator.seek(t);
    viewer.animator.pause();
    viewer.animator.display_progress(t);
  } else {
    viewer.animator.play();
  }
  show(viewer.animator.time);
  document.body.setAttribute("data-predik-ready", "1");
  requestAnimationFrame(tick);
})();
"""
