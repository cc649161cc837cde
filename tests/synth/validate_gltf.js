// Runs the Khronos glTF validator (npm gltf-validator) on one file and prints a JSON summary:
// {"errors": N, "warnings": N, "infos": N, "codes": {"CODE": count, ...}} (warnings and errors).
// Usage: node validate_gltf.js NODE_MODULES_DIR FILE
const path = require('path');
const fs = require('fs');
const validator = require(path.join(process.argv[2], 'gltf-validator'));
const file = process.argv[3];
const bytes = new Uint8Array(fs.readFileSync(file));
validator
  .validateBytes(bytes, {
    uri: file,
    maxIssues: 10000,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  })
  .then((report) => {
    const codes = {};
    for (const m of report.issues.messages) {
      if (m.severity > 1) continue;  // 0 error, 1 warning
      codes[m.code] = (codes[m.code] || 0) + 1;
    }
    console.log(JSON.stringify({
      errors: report.issues.numErrors,
      warnings: report.issues.numWarnings,
      infos: report.issues.numInfos,
      codes: codes,
    }));
  })
  .catch((e) => {
    console.error(String(e));
    process.exit(1);
  });
