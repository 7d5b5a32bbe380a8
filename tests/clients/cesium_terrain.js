// Drives CesiumJS in headless Chromium over a tinfit quantized-mesh pyramid and prints what it
// saw as one JSON object on stdout; tests/test_clients.py serves the page and judges the result.
//
//   node tests/clients/cesium_terrain.js < job.json
//
// job: {"url": "http://127.0.0.1:PORT/cesium_terrain.html", "chromium": "/usr/bin/chromium",
//       "profile": an empty folder for Chromium's profile, "normals": true,
//       "samples": [{"terrain": "/terrain/", "queries": [{"level": 8 | null, "lon", "lat"}, ...]}],
//       "render": null | {"terrain", "view": {west, south, east, north}, "points": [{lon, lat}],
//                         "screenshot": PATH}}
// out: {"samples": [{heights, hasVertexNormals}], "render": {heights, errors, seconds} | null,
//       "console": [{type, text}], "pageErrors": [..], "failedRequests": [..], "blocked": [..],
//       "error": what stopped the run, if anything}
"use strict";

const { main } = require("./browser");

main(async (page, job) => {
  const samples = [];
  for (const s of job.samples) {
    samples.push(await page.evaluate((t, q, n) => window.sampleHeights(t, q, n), s.terrain, s.queries, job.normals));
  }
  let render = null;
  if (job.render) {
    const r = job.render;
    render = await page.evaluate((t, v, p, n) => window.renderTerrain(t, v, p, n), r.terrain, r.view, r.points, job.normals);
    if (r.screenshot) await page.screenshot({ path: r.screenshot });
  }
  return { samples, render };
});
