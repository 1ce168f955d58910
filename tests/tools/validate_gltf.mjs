#!/usr/bin/env node
// Validates one .gltf or .glb file with the Khronos glTF Validator (npm
// `gltf-validator`, installed into the repository's node_modules by
// scripts/setup.sh).
//
//   node tests/tools/validate_gltf.mjs FILE [--json] [--warnings-are-errors]
//
// Exit status: 0 when the validator reports no error, 1 when it reports any
// (each is printed as `FILE: error: CODE at POINTER: MESSAGE`), 2 when the file
// cannot be read or the validator itself fails. Warnings, infos and hints are
// printed but do not fail, unless --warnings-are-errors is given. --json prints
// the whole report instead.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '..', '..', 'package.json'));

const args = process.argv.slice(2);
const file = args.find((a) => !a.startsWith('--'));
const wantJson = args.includes('--json');
const strict = args.includes('--warnings-are-errors');
if (!file) {
  console.error('usage: validate_gltf.mjs FILE [--json] [--warnings-are-errors]');
  process.exit(2);
}

let validator;
try {
  validator = require('gltf-validator');
} catch (e) {
  console.error(`${file}: error: the npm package gltf-validator is not installed (${e.message})`);
  process.exit(2);
}

const severityNames = ['error', 'warning', 'info', 'hint'];

try {
  const bytes = await readFile(file);
  const report = await validator.validateBytes(new Uint8Array(bytes), {
    uri: path.basename(file),
    maxIssues: 0,  // 0 = no limit
    externalResourceFunction: (uri) =>
      readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then(
        (data) => new Uint8Array(data)),
  });
  if (wantJson) {
    console.log(JSON.stringify(report, null, 2));
  }
  let failing = 0;
  for (const message of report.issues.messages) {
    const severity = severityNames[message.severity] ?? String(message.severity);
    const fails = message.severity === 0 || (strict && message.severity === 1);
    if (fails) failing += 1;
    if (!wantJson && (fails || message.severity <= 1)) {
      const where = message.pointer ?? (message.offset !== undefined ? `offset ${message.offset}` : '');
      console.log(`${file}: ${severity}: ${message.code}${where ? ` at ${where}` : ''}: ${message.message}`);
    }
  }
  if (!wantJson) {
    const i = report.issues;
    console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
  }
  process.exit(failing > 0 ? 1 : 0);
} catch (e) {
  console.error(`${file}: error: ${e && e.message ? e.message : e}`);
  process.exit(2);
}
