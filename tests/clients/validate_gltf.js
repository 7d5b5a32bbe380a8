// Runs the Khronos glTF-Validator over GLB files and prints one JSON object on stdout:
// {"<path>": {"numErrors", "numWarnings", "numInfos", "numHints", "messages": [...]}}.
// The caller (tests/test_clients.py) judges the reports; this script fails only when it cannot
// read a file or the validator throws.
//
//   node tests/clients/validate_gltf.js a.glb b.glb
"use strict";

const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

const SEVERITY = ["error", "warning", "info", "hint"];

async function validate(file) {
  const data = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    format: "glb",
    maxIssues: 0, // no limit: a truncated report could hide an error
    // A GLB of ours is self-contained: any external resource is a fault, reported as missing.
    externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri}`)),
  });
  const issues = report.issues;
  return {
    numErrors: issues.numErrors,
    numWarnings: issues.numWarnings,
    numInfos: issues.numInfos,
    numHints: issues.numHints,
    truncated: issues.truncated,
    messages: issues.messages.map((m) => ({ severity: SEVERITY[m.severity], code: m.code, message: m.message, pointer: m.pointer })),
    validatorVersion: report.validatorVersion,
  };
}

async function main(files) {
  if (files.length === 0) {
    throw new Error("usage: node validate_gltf.js FILE.glb...");
  }
  const out = {};
  for (const file of files) {
    out[file] = await validate(file);
  }
  process.stdout.write(JSON.stringify(out) + "\n");
}

main(process.argv.slice(2)).catch((err) => {
  process.stderr.write(`validate_gltf: ${err && err.message ? err.message : err}\n`);
  process.exit(1);
});
