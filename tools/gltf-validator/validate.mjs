// Validate glTF/GLB files with the Khronos glTF-Validator and print one JSON report per file.
// Usage: node validate.mjs FILE...   (prints a JSON array of reports; exit 0 unless a file
// cannot be read). The Python side (pipeline/export/validate.py) reads
// report.issues.numErrors / numWarnings and the messages.
import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

const reports = [];
for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 200,
    externalResourceFunction: (uri) =>
      readFile(path.join(path.dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  });
  reports.push(report);
}
process.stdout.write(JSON.stringify(reports));
