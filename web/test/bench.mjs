// The browser viewer's speed in headless chromium, on both backends
// (WebGPU on SwiftShader, WebGL2): a table of
// - page load to the cube's first frame;
// - open(url) to the first lit frame, for the Stanford bunny (69K
//   triangles, ascii) and genmesh's 871K-triangle torus (binary);
// - the frame time while orbiting, by two measures: the wall time per frame
//   while the pointer drags (a move, then wait for the frame it causes), and
//   the app's own work in a frame (state().frame_ms: egui and encoding, not
//   the GPU's drawing).
// Best of --runs (default 3). Usage: node web/test/bench.mjs [--runs N]
// after scripts/build-web; the torus is written to bench/data/ if missing.
import { existsSync, mkdirSync } from "node:fs";
import { execFileSync } from "node:child_process";
import { join } from "node:path";
import { chromium } from "playwright-core";
import { modes, serve } from "./serve.mjs";

const root = new URL("../..", import.meta.url).pathname;
const corpus = process.env.MESHLIGHT_CORPUS || join(root, "../shared/corpus");
const data = join(root, "bench/data");
const runs = Number(process.argv[process.argv.indexOf("--runs") + 1]) || 3;
if (!existsSync(join(data, "mid_le.ply"))) {
  mkdirSync(data, { recursive: true });
  execFileSync("python3", [join(root, "../shared/bench/genmesh.py"), "torus", "--triangles", "871K",
    "--out", join(data, "mid_le.ply")]);
}
const { base, close } = await serve(join(root, "target/web"), { "/corpus/": corpus, "/data/": data });
const inputs = { "bunny (69K)": "corpus/stanford/bun_zipper.ply", "871K torus": "data/mid_le.ply" };
const best = (xs) => Math.min(...xs);
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

const rows = [];
for (const [mode, args] of Object.entries(modes)) {
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", headless: true, args });
  const ready = [];
  const results = {};
  for (let run = 0; run < runs; run++) {
    const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    const t0 = Date.now();
    await page.goto(base);
    await page.evaluate(() => window.meshlight.ready);
    ready.push(Date.now() - t0);
    for (const [name, url] of Object.entries(inputs)) {
      const r = (results[name] ||= { open: [], wall: [], own: [] });
      const ms = await page.evaluate(async (u) => {
        const t = performance.now();
        await window.meshlight.open(u);
        return performance.now() - t;
      }, url);
      r.open.push(ms);
      // Orbit: drag across the view, a frame per move.
      const st = await page.evaluate(() => window.meshlight.state());
      const [x, y, w, h] = st.view;
      await page.mouse.move(x + w / 2, y + h / 2);
      await page.mouse.down();
      const moves = 40;
      let own = 0;
      const t = Date.now();
      for (let i = 1; i <= moves; i++) {
        const before = (await page.evaluate(() => window.meshlight.state())).drawn;
        await page.mouse.move(x + w / 2 + 4 * i, y + h / 2 + i);
        for (;;) {
          const s = await page.evaluate(() => window.meshlight.state());
          if (s.drawn > before) { own += s.frame_ms; break; }
        }
      }
      r.wall.push((Date.now() - t) / moves);
      r.own.push(own / moves);
      await page.mouse.up();
    }
    await page.close();
  }
  rows.push([mode, "page load to the cube", best(ready), median(ready), ""]);
  for (const [name, r] of Object.entries(results)) {
    rows.push([mode, `${name}: open() to first lit frame`, best(r.open), median(r.open), name.startsWith("bunny") ? "2000" : ""]);
    rows.push([mode, `${name}: orbit, wall ms per frame`, best(r.wall), median(r.wall), ""]);
    rows.push([mode, `${name}: orbit, the app's own ms`, best(r.own), median(r.own), ""]);
  }
  await browser.close();
}
close();
console.log(`\nheadless chromium ${execFileSync(process.env.CHROMIUM || "/usr/bin/chromium", ["--version"], { stdio: ["ignore", "pipe", "ignore"] }).toString().trim()}, 1280x800 page, best and median of ${runs}\n`);
console.log("| backend | what | best ms | median ms | goal ms |");
console.log("|---|---|---:|---:|---:|");
for (const [mode, what, b, m, goal] of rows) {
  console.log(`| ${mode} | ${what} | ${b.toFixed(0)} | ${m.toFixed(0)} | ${goal} |`);
}
