#!/usr/bin/env node
// Validate glTF 2.0 files (.glb / .gltf) with the Khronos glTF Validator.
//
//   node tools/validate_gltf.mjs FILE...
//
// Prints one JSON document on stdout:
//   {"validator": "<version>", "files": [{"file", "errors", "warnings", "infos", "hints",
//     "messages": [{"code", "severity", "message", "pointer"}], "info": {...}}]}
// severity: 0 error, 1 warning, 2 info, 3 hint (the validator's numbering).
// Exit status: 0 when no file has errors, 1 when some file has errors or cannot be read,
// 2 for a usage error. External resources (a .gltf's .bin and images) are loaded
// relative to the file, so they are validated too.
import { readFile } from "node:fs/promises";
import path from "node:path";
import * as validator from "gltf-validator";

async function validateFile(file) {
  const full = path.resolve(file);
  let bytes;
  try {
    bytes = new Uint8Array(await readFile(full));
  } catch (err) {
    return { file, errors: 1, warnings: 0, infos: 0, hints: 0,
             messages: [{ code: "IO_ERROR", severity: 0, message: String(err), pointer: "" }] };
  }
  try {
    const report = await validator.validateBytes(bytes, {
      uri: path.basename(full),
      maxIssues: 0,
      writeTimestamp: false,
      externalResourceFunction: async (uri) =>
        new Uint8Array(await readFile(path.resolve(path.dirname(full), decodeURIComponent(uri)))),
    });
    const issues = report.issues;
    return {
      file,
      errors: issues.numErrors,
      warnings: issues.numWarnings,
      infos: issues.numInfos,
      hints: issues.numHints,
      messages: issues.messages.map((m) => ({
        code: m.code, severity: m.severity, message: m.message, pointer: m.pointer ?? "",
      })),
      info: report.info ?? {},
    };
  } catch (err) {
    return { file, errors: 1, warnings: 0, infos: 0, hints: 0,
             messages: [{ code: "VALIDATOR_FAILED", severity: 0, message: String(err), pointer: "" }] };
  }
}

const files = process.argv.slice(2);
if (files.length === 0 || files.includes("-h") || files.includes("--help")) {
  process.stderr.write("usage: node tools/validate_gltf.mjs FILE...\n");
  process.exit(files.length === 0 ? 2 : 0);
}
const results = [];
for (const file of files) {
  results.push(await validateFile(file));
}
process.stdout.write(JSON.stringify({ validator: validator.version(), files: results }, null, 2) + "\n");
// exitCode, not exit(): exit() would cut a report longer than the pipe's 64 KiB buffer.
process.exitCode = results.some((r) => r.errors > 0) ? 1 : 0;
