// Draws tinfit's textured GLB tiles with three.js in headless Chromium (WebGL by SwiftShader)
// and prints the pictures as one JSON object; tests/test_clients.py serves the page and judges.
//
//   node tests/clients/three_tiles.js < job.json
//
// job: {"url": "http://127.0.0.1:PORT/three_tiles.html", "chromium", "profile",
//       "tiles": [URL paths of .glb], "bounds": {west, east, south, north}, "size": 512}
// out: {"renders": {"file": {textures, constants, red}, "repeat": {...}}, "console", "pageErrors",
//       "failedRequests", "blocked", "error"?}
"use strict";

const { main } = require("./browser");

main(async (page, job) => {
  const renders = {};
  for (const wrap of ["file", "repeat"]) {
    renders[wrap] = await page.evaluate((t, b, s, w) => window.renderTiles(t, b, s, w), job.tiles, job.bounds, job.size, wrap);
  }
  return { renders };
});
