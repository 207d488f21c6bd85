// Validates glTF/GLB files with the Khronos glTF-Validator (npm "gltf-validator").
// Usage: node validate-gltf.mjs FILE... ; exits non-zero if any file has an error.
// NODE_PATH must point at the node_modules folder that holds gltf-validator.
import { createRequire } from "module";
import fs from "fs";
const require = createRequire(process.env.NODE_PATH ? process.env.NODE_PATH + "/" : import.meta.url);
const validator = require("gltf-validator");

let failed = 0;
for (const path of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(path)), {
    uri: path,
    maxIssues: 0,
  });
  const i = report.issues;
  console.log(`${path}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos`);
  for (const m of i.messages) {
    if (m.severity <= 1) console.log(`  [${m.severity === 0 ? "error" : "warning"}] ${m.code} ${m.pointer ?? ""}: ${m.message}`);
  }
  if (i.numErrors > 0) failed++;
}
process.exit(failed ? 1 : 0);
