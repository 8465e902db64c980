// Validates .glb/.gltf files with the Khronos glTF validator.
//
//   node validate.mjs FILE...
//
// Prints, per file, the issue counts and every issue as one JSON line; exits 1 when any file has
// an error or a warning (infos and hints are allowed), 2 on a usage or read failure.
import { readFileSync } from 'node:fs';
import validator from 'gltf-validator';

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node validate.mjs FILE...');
  process.exit(2);
}

let failed = false;
for (const file of files) {
  let report;
  try {
    const bytes = readFileSync(file);
    report = await validator.validateBytes(new Uint8Array(bytes), { uri: file, maxIssues: 0, writeTimestamp: false });
  } catch (e) {
    console.error(`${file}: cannot validate: ${e}`);
    process.exit(2);
  }
  const issues = report.issues;
  const counts = {
    numErrors: issues.numErrors,
    numWarnings: issues.numWarnings,
    numInfos: issues.numInfos,
    numHints: issues.numHints,
  };
  console.log(JSON.stringify({ file, ...counts }));
  for (const m of issues.messages) {
    console.log(JSON.stringify({ file, code: m.code, severity: m.severity, pointer: m.pointer, message: m.message }));
  }
  if (issues.numErrors > 0 || issues.numWarnings > 0) {
    failed = true;
  }
}
process.exit(failed ? 1 : 0);
