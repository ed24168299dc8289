// The Khronos glTF-Validator on .glb files: prints each report's issues and
// exits 1 unless every file has 0 errors and 0 warnings.
//
//   node tests/js/validate_glb.mjs FILE.glb...
import { readFileSync } from 'node:fs';
import validator from 'gltf-validator';

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: validate_glb.mjs FILE.glb...');
  process.exit(2);
}
let bad = 0;
for (const file of files) {
  let report;
  try {
    report = await validator.validateBytes(new Uint8Array(readFileSync(file)), {
      uri: file,
      maxIssues: 100,
    });
  } catch (e) {
    console.error(`${file}: the validator failed: ${e}`);
    bad++;
    continue;
  }
  const i = report.issues;
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ` +
              `${i.numInfos} infos, ${i.numHints} hints`);
  for (const m of i.messages) {
    console.log(`  ${['error', 'warning', 'info', 'hint'][m.severity]} ` +
                `${m.code} ${m.pointer ?? ''}: ${m.message}`);
  }
  if (i.numErrors > 0 || i.numWarnings > 0) bad++;
}
process.exit(bad > 0 ? 1 : 0);
