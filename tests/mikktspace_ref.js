// Reference MikkTSpace tangents for the bumptool tests (npm package `mikktspace`, a WASM build of
// the reference algorithm). Usage: node tests/mikktspace_ref.js IN.bin OUT.bin
// IN.bin: uint32 corner count C (a multiple of 3: an unindexed triangle list), then float32
// positions (C*3), normals (C*3), uvs (C*2), little-endian. OUT.bin: float32 tangents (C*4).
"use strict";
const fs = require("fs");

let generateTangents;
try {
  ({ generateTangents } = require("mikktspace"));
} catch (err) {
  process.stderr.write(
    "mikktspace_ref: cannot load the npm package 'mikktspace' (run `make setup`): " +
      err.message + "\n"
  );
  process.exit(3);
}

const [inPath, outPath] = process.argv.slice(2);
if (!inPath || !outPath) {
  process.stderr.write("usage: node mikktspace_ref.js IN.bin OUT.bin\n");
  process.exit(2);
}
const buf = fs.readFileSync(inPath);
const count = buf.readUInt32LE(0);
if (count % 3 !== 0 || buf.length !== 4 + count * 8 * 4) {
  process.stderr.write(`mikktspace_ref: bad input size ${buf.length} for ${count} corners\n`);
  process.exit(2);
}
// Copy into an aligned buffer (the Buffer's offset need not be a multiple of 4).
const floats = new Float32Array(count * 8);
new Uint8Array(floats.buffer).set(buf.subarray(4));
const positions = floats.subarray(0, count * 3);
const normals = floats.subarray(count * 3, count * 6);
const uvs = floats.subarray(count * 6, count * 8);

const tangents = generateTangents(positions, normals, uvs);
if (tangents.length !== count * 4) {
  process.stderr.write(`mikktspace_ref: got ${tangents.length} values, expected ${count * 4}\n`);
  process.exit(1);
}
fs.writeFileSync(outPath, Buffer.from(tangents.buffer, tangents.byteOffset, tangents.byteLength));
