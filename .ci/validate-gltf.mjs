// Validates a glTF or GLB file with the Khronos glTF validator (npm package gltf-validator,
// installed into .ci/node_modules by .ci/run).
//
// Usage: node .ci/validate-gltf.mjs FILE
// Prints the validator's report as JSON on stdout. Exit status: 0 no errors, 1 errors found,
// 2 the file could not be read or validated, 3 the validator is not installed.
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
let validator;
try {
  validator = require("gltf-validator");
} catch (e) {
  console.error("gltf-validator is not installed: run .ci/run, or");
  console.error("  npm install --prefix .ci --no-save --no-package-lock gltf-validator@2.0.0-dev.3.10");
  process.exit(3);
}

const file = process.argv[2];
if (!file) {
  console.error("usage: node .ci/validate-gltf.mjs FILE");
  process.exit(2);
}
let bytes;
try {
  bytes = new Uint8Array(readFileSync(file));
} catch (e) {
  console.error(`${file}: ${e.message}`);
  process.exit(2);
}
validator
  .validateBytes(bytes, { uri: file, maxIssues: 1000 })
  .then(
    (report) => {
      console.log(JSON.stringify(report, null, 2));
      process.exit(report.issues.numErrors > 0 ? 1 : 0);
    },
    (error) => {
      console.error(`${file}: ${error}`);
      process.exit(2);
    },
  );
