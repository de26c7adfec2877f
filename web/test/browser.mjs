// The browser viewer in a real browser: Debian's chromium, headless, driven
// by playwright-core, against target/web served from 127.0.0.1. Run twice:
// WebGPU on SwiftShader, and WebGL2 only. Usage: node web/test/browser.mjs
// (after scripts/build-web); MESHLIGHT_CORPUS names the corpus.
import { readFile, writeFile, mkdtemp } from "node:fs/promises";
import { execFileSync } from "node:child_process";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { inflateSync } from "node:zlib";
import { chromium } from "playwright-core";
import { modes, serve } from "./serve.mjs";

const root = new URL("../..", import.meta.url).pathname;
const site = join(root, "target/web");
const corpus = process.env.MESHLIGHT_CORPUS || join(root, "../shared/corpus");
const browser_path = process.env.CHROMIUM || "/usr/bin/chromium";
const meshlight_bin = process.env.MESHLIGHT_BIN || join(root, "target/debug/meshlight");
const work = await mkdtemp(join(tmpdir(), "meshlight-web-"));

// An 8-bit RGB or RGBA PNG, non-interlaced: {w, h, px: RGB bytes}.
function decodePng(buf) {
  let at = 8, w = 0, h = 0, type = 0;
  const idat = [];
  while (at < buf.length) {
    const n = buf.readUInt32BE(at), kind = buf.toString("ascii", at + 4, at + 8);
    const data = buf.subarray(at + 8, at + 8 + n);
    if (kind === "IHDR") { w = data.readUInt32BE(0); h = data.readUInt32BE(4); type = data[9]; }
    if (kind === "IDAT") idat.push(data);
    at += 12 + n;
  }
  const bpp = type === 6 ? 4 : 3, stride = w * bpp, raw = inflateSync(Buffer.concat(idat));
  const img = Buffer.alloc(h * stride), px = Buffer.alloc(w * h * 3);
  for (let y = 0; y < h; y++) {
    const f = raw[y * (stride + 1)];
    for (let x = 0; x < stride; x++) {
      const v = raw[y * (stride + 1) + 1 + x];
      const a = x >= bpp ? img[y * stride + x - bpp] : 0, b = y > 0 ? img[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y > 0 ? img[(y - 1) * stride + x - bpp] : 0;
      let p = 0;
      if (f === 1) p = a; else if (f === 2) p = b; else if (f === 3) p = (a + b) >> 1;
      else if (f === 4) { const q = a + b - c, pa = Math.abs(q - a), pb = Math.abs(q - b), pc = Math.abs(q - c); p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      img[y * stride + x] = (v + p) & 255;
    }
  }
  for (let i = 0; i < w * h; i++) for (let k = 0; k < 3; k++) px[i * 3 + k] = img[i * bpp + k];
  return { w, h, px };
}

// The GPU tests' rule: the mean difference over the pixels the CPU image
// covers (not its background, taken at a corner), in 1/255 units.
function coveredMean(cpu, page) {
  const bg = [cpu.px[0], cpu.px[1], cpu.px[2]];
  let sum = 0, n = 0;
  for (let i = 0; i < cpu.w * cpu.h; i++) {
    const o = i * 3;
    if (cpu.px[o] === bg[0] && cpu.px[o + 1] === bg[1] && cpu.px[o + 2] === bg[2]) continue;
    for (let k = 0; k < 3; k++) sum += Math.abs(cpu.px[o + k] - page.px[o + k]);
    n += 3;
  }
  return { mean: n ? sum / n : Infinity, covered: n / 3 };
}

// A big mesh to drop on the page: genmesh's 871K-triangle torus (16.5 MB,
// two of the page's 8 MiB file slices and many parsing steps).
const genmesh = join(root, "../shared/bench/genmesh.py");
execFileSync("python3", [genmesh, "torus", "--triangles", "871K", "--out", join(work, "torus871k.ply")]);
// A coloured cloud without normals (two nested Fibonacci spheres coloured
// by position): drawn unlit, with eye-dome lighting by default.
{
  const rows = [];
  for (const [n, r] of [[12000, 1.0], [5000, 0.6]]) {
    const golden = Math.PI * (3 - Math.sqrt(5));
    for (let i = 0; i < n; i++) {
      const y = 1 - (2 * (i + 0.5)) / n, s = Math.sqrt(1 - y * y), t = golden * i;
      const p = [Math.cos(t) * s * r, y * r, Math.sin(t) * s * r];
      const c = p.map((v) => Math.floor((v * 0.5 + 0.5) * 255));
      rows.push(`${p.join(" ")} ${c.join(" ")}`);
    }
  }
  await writeFile(join(work, "edl_cloud.ply"),
    `ply\nformat ascii 1.0\nelement vertex ${rows.length}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n${rows.join("\n")}\n`);
}
// assimp's test models (Debian's assimp-testmodels), for the other formats.
const assimp = process.env.MESHLIGHT_ASSIMP || "/usr/share/assimp/models";
const { base, close } = await serve(site, { "/corpus/": corpus, "/work/": work, "/assimp/": assimp });
let failures = 0;
const check = (ok, what) => {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures += 1;
};

for (const [mode, args] of Object.entries(modes)) {
  const browser = await chromium.launch({ executablePath: browser_path, headless: true, args });
  const page = await browser.newPage({ viewport: { width: 1000, height: 700 } });
  const console_lines = [];
  page.on("console", (m) => console_lines.push(m.text()));
  page.on("pageerror", (e) => console_lines.push(String(e)));
  await page.goto(base);
  const t0 = Date.now();
  const ready = await page.evaluate(() => window.meshlight.ready.then((s) => s, (e) => ({ error: String(e) })));
  const ready_ms = Date.now() - t0;
  check(!ready.error && ready.mesh === "example:cube", `${mode}: the bare page shows the lecture cube (${JSON.stringify(ready)})`);
  check((await page.evaluate(() => window.meshlight.backend())) === mode, `${mode}: the backend is ${mode}`);
  // The canvas shows something: the view is not one colour.
  const shot = await page.screenshot();
  check(shot.length > 20000, `${mode}: the page is drawn (${shot.length} bytes of PNG)`);
  const open = (url) => page.evaluate((u) => window.meshlight.open(u).then((s) => s, (e) => ({ error: String(e) })), url);
  const t1 = Date.now();
  const bunny = await open("corpus/stanford/bun_zipper.ply");
  const bunny_ms = Date.now() - t1;
  check(!bunny.error && bunny.triangles === 69451, `${mode}: open() shows the bunny, 69,451 triangles (${JSON.stringify(bunny)})`);
  const bad = await open("corpus/malformed/plyodine_ply_ascii_entry_bad_float.ply");
  check(bad.error && bad.error.includes("plyodine_ply_ascii_entry_bad_float.ply") && /line \d+/.test(bad.error),
        `${mode}: a malformed file's error names the file and the line (${bad.error})`);
  const again = await open("corpus/stanford/bun_zipper.ply");
  check(!again.error && again.triangles === 69451, `${mode}: a good file opens after the bad one`);
  const scene = await page.evaluate(() => window.meshlight.scene());
  check(scene.includes("[camera]") && scene.includes("[render]"), `${mode}: scene() gives the scene as TOML`);
  // The page's 3-D view against `meshlight render --scene` of the page's
  // own scene (the CPU rasterizer), by the GPU tests' rule: the bunny, a
  // flat-shaded mesh (WebGL2 takes flat inputs from a triangle's last
  // vertex), a coloured point cloud, and shadows on the ground. The light
  // gizmos are hidden first (G).
  await page.focus("#meshlight_canvas");
  await page.keyboard.press("g");
  const frames_after = async (n) => {
    for (let i = 0; i < 500; i++) {
      const s = await page.evaluate(() => window.meshlight.state());
      if (s.frames >= n) return s;
      await new Promise((r) => setTimeout(r, 20));
    }
    throw new Error("no frames");
  };
  const compare = async (what, file, edit) => {
    if (edit) {
      const toml = edit(await page.evaluate(() => window.meshlight.scene()));
      const before = (await page.evaluate(() => window.meshlight.state())).frames;
      await page.evaluate((t) => window.meshlight.setScene(t), toml);
      await frames_after(before + 1);
    }
    // Whatever the change started (new buffers, shadow maps) has landed.
    await new Promise((r) => setTimeout(r, 300));
    const st = await page.evaluate(() => window.meshlight.state());
    const [x, y, w, h] = st.view.map(Math.round);
    const toml = await page.evaluate(() => window.meshlight.scene());
    const scene_file = join(work, `${mode}.toml`), cpu_file = join(work, `${mode}.png`);
    await writeFile(scene_file, toml);
    const path = file.startsWith("/") ? file : join(corpus, file);
    execFileSync(meshlight_bin, ["render", path, "--scene", scene_file, "--size", `${w}x${h}`, "-o", cpu_file]);
    const shot = decodePng(await page.screenshot({ clip: { x, y, width: w, height: h } }));
    const cpu = decodePng(await readFile(cpu_file));
    const { mean, covered } = coveredMean(cpu, shot);
    check(covered > 500 && mean <= 2.0,
          `${mode}: ${what} matches meshlight render --scene (mean ${mean.toFixed(3)}/255 over ${covered} covered pixels)`);
  };
  await compare("the bunny", "stanford/bun_zipper.ply");
  await compare("the bunny, flat-shaded", "stanford/bun_zipper.ply", (t) => t.replace(/^shading = .*$/m, 'shading = "flat"'));
  const cloud = await open("corpus/loaders_gl/ripple_bin.ply");
  check(!cloud.error && cloud.vertices === 10201, `${mode}: a coloured point cloud opens (${JSON.stringify(cloud)})`);
  await compare("a coloured point cloud", "loaders_gl/ripple_bin.ply");
  const edl_cloud = await open("work/edl_cloud.ply");
  check(!edl_cloud.error && edl_cloud.vertices === 17000, `${mode}: a coloured cloud without normals opens (${JSON.stringify(edl_cloud)})`);
  await compare("a coloured cloud with eye-dome lighting", join(work, "edl_cloud.ply"));
  await compare("the same cloud, eye-dome lighting off", join(work, "edl_cloud.ply"),
    (t) => t.replace(/^edl = .*$/m, "edl = false"));
  // A 3D Gaussian Splatting capture, drawn as splats (WebGPU: instanced
  // quads; WebGL2, whose vertex shaders read no storage buffers: the CPU
  // splat renderer), against `meshlight render` of the page's scene.
  const splats = await open("corpus/loaders_gl/gaussian_train-1000.ply");
  check(!splats.error && splats.vertices === 1000, `${mode}: a 3D Gaussian Splatting capture opens (${JSON.stringify(splats)})`);
  await compare("a 3D Gaussian Splatting capture", "loaders_gl/gaussian_train-1000.ply");
  // The other formats (issue 39) open by URL and draw as the CLI draws
  // them: a binary STL (welded), a GLB (node transforms, material colours)
  // and a textured GLB (its PNG inside it, as ρd through the mip levels).
  for (const [what, rel] of [["a binary STL", "STL/Wuson.stl"], ["a GLB", "glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb"],
                             ["a textured GLB", "glTF2/BoxTextured-glTF-Binary/BoxTextured.glb"],
                             // By URL, the files a model names are fetched beside it.
                             ["a .gltf whose .bin and PNG are fetched beside it", "glTF2/BoxTextured-glTF/BoxTextured.gltf"],
                             ["an OBJ whose MTL and five JPEGs are fetched beside it", "OBJ/spider.obj"]]) {
    const s = await open(`assimp/${rel}`);
    check(!s.error && s.triangles > 0, `${mode}: ${what} opens (${JSON.stringify(s)})`);
    await compare(what, join(assimp, rel));
  }
  // A glTF dropped together with its .bin and its PNG (as a user drops a
  // folder's files): the model opens, finds both by name, and draws as
  // the CLI draws the file on disk, texture and all.
  const together = await page.evaluate(async (files) => {
    const dt = new DataTransfer();
    for (const [url, name] of files) dt.items.add(new File([await (await fetch(url)).blob()], name));
    const before = window.meshlight.state();
    document.getElementById("meshlight_canvas")
      .dispatchEvent(new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true }));
    for (;;) {
      await new Promise((r) => setTimeout(r, 5));
      const s = window.meshlight.state();
      if (s.loads > before.loads && !s.loading) return s;
    }
  }, [["assimp/glTF2/BoxTextured-glTF/BoxTextured0.bin", "BoxTextured0.bin"],
      ["assimp/glTF2/BoxTextured-glTF/BoxTextured.gltf", "BoxTextured.gltf"],
      ["assimp/glTF2/BoxTextured-glTF/CesiumLogoFlat.png", "CesiumLogoFlat.png"]]);
  check(!together.error && together.triangles === 12 && together.mesh === "BoxTextured.gltf",
        `${mode}: a glTF dropped with its .bin and PNG opens (${JSON.stringify(together)})`);
  await compare("a glTF dropped with its .bin and PNG", join(assimp, "glTF2/BoxTextured-glTF/BoxTextured.gltf"));
  await open("corpus/stanford/bun_zipper.ply");
  // capture(w, h): the 3-D view alone at that size, against the CLI at it.
  const url = await page.evaluate(() => window.meshlight.capture(320, 240).then((u) => u, (e) => "error: " + e));
  // On WebGL2 the CPU rasterizer draws it (a GPU read-back took the tab
  // down there): the same picture by another route.
  check(url.startsWith("data:image/png;base64,"), `${mode}: capture() gives a PNG data URL (${url.slice(0, 40)})`);
  if (url.startsWith("data:")) {
    const cap = decodePng(Buffer.from(url.split(",")[1], "base64"));
    const scene_file = join(work, `${mode}-capture.toml`), cpu_file = join(work, `${mode}-capture.png`);
    await writeFile(scene_file, await page.evaluate(() => window.meshlight.scene()));
    execFileSync(meshlight_bin, ["render", join(corpus, "stanford/bun_zipper.ply"), "--scene", scene_file, "--size", "320x240", "-o", cpu_file]);
    const { mean, covered } = coveredMean(decodePng(await readFile(cpu_file)), cap);
    check(cap.w === 320 && cap.h === 240 && covered > 500 && mean <= 2.0,
          `${mode}: capture(320, 240) matches meshlight render --size 320x240 (mean ${mean.toFixed(3)}/255 over ${covered} covered pixels)`);
  }
  // A big file dropped on the page: read a slice at a time (Blob.slice),
  // parsed, built and prepared between frames: the page keeps drawing and
  // the progress bar moves, then the mesh shows.
  const drop = await page.evaluate(async (url) => {
    const blob = await (await fetch(url)).blob();
    const dt = new DataTransfer();
    dt.items.add(new File([blob], "torus871k.ply"));
    const before = window.meshlight.state(), t = performance.now();
    document.getElementById("meshlight_canvas")
      .dispatchEvent(new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true }));
    const seen = new Set(), times = [];
    let drawn_loading = 0, last = before.drawn;
    for (;;) {
      await new Promise((r) => setTimeout(r, 2));
      const s = window.meshlight.state();
      if (s.loading) {
        const k = `${s.loading.stage} ${s.loading.fraction.toFixed(2)}`;
        if (!seen.has(k)) times.push(`${k} at ${(performance.now() - t).toFixed(0)} ms`);
        seen.add(k);
        drawn_loading += s.drawn - last;
      }
      last = s.drawn;
      if (s.loads > before.loads && !s.loading) return { ...s, seen: [...seen], times, drawn_loading, ms: performance.now() - t };
    }
  }, "work/torus871k.ply");
  const reads = drop.seen.filter((k) => k.startsWith("reading the file")).length;
  const parses = drop.seen.filter((k) => k.startsWith("reading ")).length - reads;
  const later = ["building the mesh", "checking the surface", "computing normals"]
    .filter((st) => drop.seen.some((k) => k.startsWith(st))).length;
  check(!drop.error && drop.triangles === 870966 && drop.mesh === "torus871k.ply",
        `${mode}: a dropped 16.5 MB file shows (${drop.triangles} triangles, error ${drop.error})`);
  // The later stages are seen between frames (a label is set before its
  // stage runs). A stage shorter than a step's slice (orienting a
  // consistent surface takes about 60 ms here) can begin and end inside
  // one step, unseen; the binary body may parse in one step, and the
  // file's two slices may both arrive before the next frame. (Three
  // labels were asked for once; with "checking the surface" inside one
  // step, two are all a run may show: seen so in two CI runs.)
  check(drop.seen.length >= 2 && later >= 2 && drop.drawn_loading >= 4,
        `${mode}: while it loads (${drop.ms.toFixed(0)} ms) the page draws (${drop.drawn_loading} frames) and the progress moves ` +
        `(${reads} file-reading, ${parses} parsing, ${later} later stages seen: ${drop.times.join(", ")})`);
  // The load ran in steps between frames, none of them long: the page
  // logs what each stage took when the load ends. (A step runs 40 ms and
  // then to the end of the pass under way; the longest passes, over the
  // 871K mesh's vertices, take 50-70 ms on a quiet machine here. The
  // crease grouping, uncut, was one step of 420 ms of the normals' 793.
  // A busy machine slows every step alike, so the bound is a share.)
  const steps = console_lines.filter((l) => l.startsWith("meshlight steps: "))
    .map((l) => JSON.parse(l.slice("meshlight steps: ".length)))
    .filter((s) => s.name === "torus871k.ply");
  const normals = steps.find((s) => s.stage === "computing normals") || { steps: 0 };
  const longest = Math.max(...steps.map((s) => s.longest_ms));
  check(steps.length >= 3 && normals.steps >= 6 && normals.longest_ms <= 0.4 * normals.total_ms,
        `${mode}: the load runs in short steps (longest ${longest} ms: ` +
        steps.map((s) => `${s.stage}: ${s.steps} steps, longest ${s.longest_ms} ms of ${s.total_ms}`).join("; ") + ")");
  await open("corpus/stanford/bun_zipper.ply");
  // S saves the image and the scene: two downloads.
  const downloads = [];
  page.on("download", (d) => downloads.push(d.suggestedFilename()));
  await page.focus("#meshlight_canvas");
  await page.keyboard.press("s");
  // The PNG comes after a GPU read-back: up to 15 s on a busy machine.
  for (let i = 0; i < 300 && downloads.length < 2; i++) await new Promise((r) => setTimeout(r, 50));
  const want = ["meshlight.png", "meshlight.toml"];
  check(want.every((f) => downloads.includes(f)), `${mode}: S downloads ${want.join(" and ")} (${downloads.join(", ")})`);
  await compare("shadows on the ground", "stanford/bun_zipper.ply",
                (t) => t.replace(/^ground = .*$/m, "ground = true").replace(/^shadows = false$/gm, "shadows = true"));
  const missing = await open("corpus/no/such/file.ply");
  check(missing.error && missing.error.includes("404"), `${mode}: a missing URL is an error in the page (${missing.error})`);
  const panics = console_lines.filter((l) => /panicked/.test(l));
  check(panics.length === 0, `${mode}: no panic in the console${panics.length ? ": " + panics[0] : ""}`);
  console.log(`${mode}: ready in ${ready_ms} ms (page loaded to the cube's first frame), bunny open() to its first lit frame ${bunny_ms} ms`);
  await browser.close();
}
close();
if (failures) {
  console.error(`${failures} browser check(s) failed`);
  process.exit(1);
}
