import { join } from "node:path";
import { chromium } from "playwright-core";
import { modes, serve } from "./serve.mjs";
const root = new URL("../..", import.meta.url).pathname;
const { base, close } = await serve(join(root, "target/web"), { "/corpus/": process.env.MESHLIGHT_CORPUS });
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true, args: modes.webgl2 });
const page = await browser.newPage({ viewport: { width: 1000, height: 700 } });
const lines = [];
page.on("console", (m) => lines.push(m.text()));
page.on("pageerror", (e) => lines.push(String(e)));
await page.goto(base);
await page.evaluate(() => window.meshlight.ready);
const r = await Promise.race([
  page.evaluate(() => window.meshlight.open("corpus/loaders_gl/gaussian_train-1000.ply").then((s) => s, (e) => ({ error: String(e) }))),
  new Promise((res) => setTimeout(() => res("timeout"), 30000)),
]);
console.log(JSON.stringify(r));
console.log(lines.slice(-15).join("\n"));
await browser.close(); close();
