// Headless Chromium for the client tests, as this machine's closed network needs it: a page
// that may load nothing but the test's own server on 127.0.0.1, and a record of what went
// wrong on it (console errors, page errors, failed or blocked requests).
"use strict";

const puppeteer = require("puppeteer-core");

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
  // WebGL without a GPU
  "--use-gl=angle",
  "--use-angle=swiftshader",
  "--enable-unsafe-swiftshader",
  "--ignore-gpu-blocklist",
];

async function readJob() {
  const chunks = [];
  for await (const chunk of process.stdin) chunks.push(chunk);
  return JSON.parse(Buffer.concat(chunks).toString("utf8"));
}

// Runs `work(page, job)` on job.url in a fresh browser (job.chromium, job.profile) and prints
// {...its result, console, pageErrors, failedRequests, blocked, error?} as one JSON line.
async function runPage(work, { width = 800, height = 600 } = {}) {
  const job = await readJob();
  const origin = new URL(job.url).origin;
  const seen = { console: [], pageErrors: [], failedRequests: [], blocked: [] };
  const browser = await puppeteer.launch({
    executablePath: job.chromium,
    args: [...CHROMIUM_FLAGS, `--window-size=${width},${height}`],
    userDataDir: job.profile,
    protocolTimeout: 180000,
  });
  let result = {};
  try {
    const page = await browser.newPage();
    await page.setViewport({ width, height });
    page.on("console", (m) => seen.console.push({ type: m.type(), text: m.text() }));
    page.on("pageerror", (e) => seen.pageErrors.push(String(e && e.stack ? e.stack : e)));
    page.on("requestfailed", (r) => seen.failedRequests.push(`${r.url()}: ${r.failure() ? r.failure().errorText : "failed"}`));
    page.on("response", (r) => {
      if (r.status() >= 400) seen.failedRequests.push(`${r.url()}: HTTP ${r.status()}`);
    });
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
    try {
      await page.goto(job.url, { waitUntil: "load", timeout: 120000 });
      await page.waitForFunction("window.pageReady === true", { timeout: 60000 });
      result = await work(page, job);
    } catch (err) {
      // What the page said before it failed is what explains the failure.
      seen.error = String(err && err.message ? err.message : err);
    }
  } finally {
    await browser.close();
  }
  process.stdout.write(JSON.stringify({ ...result, ...seen }) + "\n");
}

function main(work, options) {
  runPage(work, options).catch((err) => {
    process.stderr.write(`${process.argv[1]}: ${err && err.stack ? err.stack : err}\n`);
    process.exit(1);
  });
}

module.exports = { main };
