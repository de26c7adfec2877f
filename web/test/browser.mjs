// The browser viewer in a real browser: Debian's chromium, headless, driven
// by playwright-core, against target/web served from 127.0.0.1. Run twice:
// WebGPU on SwiftShader, and WebGL2 only. Usage: node web/test/browser.mjs
// (after scripts/build-web); MESHLIGHT_CORPUS names the corpus.
import { createServer } from "node:http";
import { readFile } from "node:fs/promises";
import { extname, join, normalize } from "node:path";
import { chromium } from "playwright-core";

const root = new URL("../..", import.meta.url).pathname;
const site = join(root, "target/web");
const corpus = process.env.MESHLIGHT_CORPUS || join(root, "../shared/corpus");
const browser_path = process.env.CHROMIUM || "/usr/bin/chromium";

const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm" };
const server = createServer(async (req, res) => {
  const path = normalize(decodeURIComponent(new URL(req.url, "http://x").pathname));
  const file = path.startsWith("/corpus/")
    ? join(corpus, path.slice("/corpus/".length))
    : join(site, path === "/" ? "index.html" : path);
  try {
    const body = await readFile(file);
    res.writeHead(200, { "content-type": types[extname(file)] || "application/octet-stream" });
    res.end(body);
  } catch {
    res.writeHead(404);
    res.end("not found");
  }
});
await new Promise((r) => server.listen(0, "127.0.0.1", r));
const base = `http://127.0.0.1:${server.address().port}/`;

const modes = {
  webgpu: ["--enable-unsafe-webgpu", "--enable-features=Vulkan", "--use-vulkan=swiftshader",
           "--use-webgpu-adapter=swiftshader", "--enable-unsafe-swiftshader",
           // Without it the compositor cannot share the WebGPU canvas's
           // images here, and the page draws nothing.
           "--use-angle=swiftshader"],
  webgl2: ["--disable-features=WebGPU", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"],
};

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
  const missing = await open("corpus/no/such/file.ply");
  check(missing.error && missing.error.includes("404"), `${mode}: a missing URL is an error in the page (${missing.error})`);
  const scene = await page.evaluate(() => window.meshlight.scene());
  check(scene.includes("[camera]") && scene.includes("[render]"), `${mode}: scene() gives the scene as TOML`);
  const panics = console_lines.filter((l) => /panicked/.test(l));
  check(panics.length === 0, `${mode}: no panic in the console${panics.length ? ": " + panics[0] : ""}`);
  console.log(`${mode}: ready in ${Date.now() - t0} ms (page load to the cube), bunny open() to its first lit frame ${bunny_ms} ms`);
  await browser.close();
}
server.close();
if (failures) {
  console.error(`${failures} browser check(s) failed`);
  process.exit(1);
}
