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

const puppeteer = require("puppeteer-core");

// Chromium as the machine's closed network needs it: nothing but the page's own server.
const CHROMIUM_FLAGS = [
  "--headless=new",
  "--no-sandbox", // the tests run as root in CI
  "--disable-dev-shm-usage",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-default-apps",
  "--disable-sync",
  "--disable-quic",
  "--no-first-run",
  "--no-default-browser-check",
  // WebGL without a GPU, for the Viewer
  "--use-gl=angle",
  "--use-angle=swiftshader",
  "--enable-unsafe-swiftshader",
  "--ignore-gpu-blocklist",
  "--window-size=800,600",
];

async function readStdin() {
  const chunks = [];
  for await (const chunk of process.stdin) chunks.push(chunk);
  return JSON.parse(Buffer.concat(chunks).toString("utf8"));
}

async function main() {
  const job = await readStdin();
  const origin = new URL(job.url).origin;
  const seen = { console: [], pageErrors: [], failedRequests: [], blocked: [] };
  const browser = await puppeteer.launch({
    executablePath: job.chromium,
    args: CHROMIUM_FLAGS,
    userDataDir: job.profile,
    protocolTimeout: 180000,
  });
  try {
    const page = await browser.newPage();
    await page.setViewport({ width: 800, height: 600 });
    page.on("console", (m) => seen.console.push({ type: m.type(), text: m.text() }));
    page.on("pageerror", (e) => seen.pageErrors.push(String(e && e.stack ? e.stack : e)));
    page.on("requestfailed", (r) => seen.failedRequests.push(`${r.url()}: ${r.failure() ? r.failure().errorText : "failed"}`));
    page.on("response", (r) => {
      if (r.status() >= 400) seen.failedRequests.push(`${r.url()}: HTTP ${r.status()}`);
    });
    // Only the test's own server: anything else (a default imagery or ion service) is a fault.
    await page.setRequestInterception(true);
    page.on("request", (r) => {
      const url = r.url();
      if (url.startsWith(origin + "/") || url.startsWith("data:") || url.startsWith("blob:")) {
        r.continue();
      } else {
        seen.blocked.push(url);
        r.abort("blockedbyclient");
      }
    });
    const samples = [];
    let render = null;
    try {
      await page.goto(job.url, { waitUntil: "load", timeout: 120000 });
      await page.waitForFunction("window.pageReady === true", { timeout: 60000 });
      for (const s of job.samples) {
        samples.push(await page.evaluate((t, q, n) => window.sampleHeights(t, q, n), s.terrain, s.queries, job.normals));
      }
      if (job.render) {
        const r = job.render;
        render = await page.evaluate((t, v, p, n) => window.renderTerrain(t, v, p, n), r.terrain, r.view, r.points, job.normals);
        if (r.screenshot) await page.screenshot({ path: r.screenshot });
      }
    } catch (err) {
      // What the page said before it failed is what explains the failure.
      seen.error = String(err && err.message ? err.message : err);
    }
    process.stdout.write(JSON.stringify({ samples, render, ...seen }) + "\n");
  } finally {
    await browser.close();
  }
}

main().catch((err) => {
  process.stderr.write(`cesium_terrain: ${err && err.stack ? err.stack : err}\n`);
  process.exit(1);
});
