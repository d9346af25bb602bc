// Run the Khronos glTF-Validator (npm package `gltf-validator`) on glTF/GLB files.
// Usage: node tests/gltf_validate.mjs FILE [FILE...]
// Prints one JSON array on stdout: for each file {"file": ..., "report": <validator report>}
// (the report's `issues` has numErrors, numWarnings, numInfos, numHints and `messages`).
// Exit code 0 when every file was validated (whatever it found), 3 when the validator is missing,
// 2 on bad usage or a file the validator could not even parse as glTF.
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
let validator;
try {
  validator = require("gltf-validator");
} catch (err) {
  process.stderr.write(
    "gltf_validate: cannot load the npm package 'gltf-validator' (run `make setup`): " +
      err.message + "\n"
  );
  process.exit(3);
}

const files = process.argv.slice(2);
if (files.length === 0) {
  process.stderr.write("usage: node gltf_validate.mjs FILE [FILE...]\n");
  process.exit(2);
}

const results = [];
for (const file of files) {
  const full = path.resolve(file);
  const data = new Uint8Array(fs.readFileSync(full));
  try {
    const report = await validator.validateBytes(data, {
      uri: path.basename(full),
      maxIssues: 1000,
      writeTimestamp: false,
      externalResourceFunction: (uri) =>
        new Promise((resolve, reject) => {
          const resource = path.resolve(path.dirname(full), decodeURIComponent(uri));
          fs.readFile(resource, (err, bytes) => (err ? reject(err.toString()) : resolve(bytes)));
        }),
    });
    results.push({ file, report });
  } catch (err) {
    process.stderr.write(`gltf_validate: ${file}: ${err}\n`);
    process.exit(2);
  }
}
process.stdout.write(JSON.stringify(results) + "\n");
