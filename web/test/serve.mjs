// What the browser test and the browser bench share: a static server on
// 127.0.0.1, and chromium's flags for each backend.
import { createServer } from "node:http";
import { readFile } from "node:fs/promises";
import { extname, join, normalize } from "node:path";

const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm" };

// Serves `site` at /, and each folder of `mounts` ({"/corpus/": dir}) at
// its prefix: {base, close}.
export async function serve(site, mounts = {}) {
  const server = createServer(async (req, res) => {
    const path = normalize(decodeURIComponent(new URL(req.url, "http://x").pathname));
    const mount = Object.keys(mounts).find((m) => path.startsWith(m));
    const file = mount
      ? join(mounts[mount], path.slice(mount.length))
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
  return { base: `http://127.0.0.1:${server.address().port}/`, close: () => server.close() };
}

export const modes = {
  webgpu: ["--enable-unsafe-webgpu", "--enable-features=Vulkan", "--use-vulkan=swiftshader",
           "--use-webgpu-adapter=swiftshader", "--enable-unsafe-swiftshader",
           // Without it the compositor cannot share the WebGPU canvas's
           // images here, and the page draws nothing.
           "--use-angle=swiftshader"],
  webgl2: ["--disable-features=WebGPU", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"],
};
