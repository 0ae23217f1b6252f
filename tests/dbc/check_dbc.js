#!/usr/bin/env node
// Cross-checks docs/can/excavator.dbc against the C++ codecs with an independent DBC parser
// (candied). Usage: node check_dbc.js <excavator.dbc> <dbc_samples executable>
// The helper prints frames encoded by the C++ codecs with their physical values; every frame must
// decode with the DBC to the same values, every DBC message and signal must be exercised.
'use strict';
const fs = require('fs');
const { execFileSync } = require('child_process');

let candied;
try {
  candied = require('candied');
} catch (error) {
  console.error('check_dbc: candied is not installed: run `npm ci` in tests/dbc');
  process.exit(1);
}
const { Dbc, Can } = candied;

// The samples command may be prefixed by an emulator (qemu-user in cross builds).
const [dbcPath, ...samplesCommand] = process.argv.slice(2);
if (!dbcPath || samplesCommand.length === 0) {
  console.error('usage: check_dbc.js <excavator.dbc> <dbc_samples executable>');
  process.exit(2);
}

const dbc = new Dbc();
const database = dbc.load(fs.readFileSync(dbcPath, 'utf8'));
const can = new Can();
can.database = database;
const samples = JSON.parse(execFileSync(samplesCommand[0], samplesCommand.slice(1), { encoding: 'utf8', maxBuffer: 64 << 20 }));

const failures = [];
const seenSignals = new Set();
const seenMessages = new Set();
const byId = new Map();
for (const message of database.messages.values()) {
  byId.set(message.id, message);
}
let checked = 0;
for (const sample of samples) {
  const tag = `id 0x${sample.id.toString(16)} [${sample.data.join(' ')}]`;
  const message = byId.get(sample.id);
  if (!message) {
    failures.push(`${tag}: no message with this id in the DBC`);
    continue;
  }
  seenMessages.add(message.name);
  if (message.dlc !== sample.dlc) {
    failures.push(`${tag}: DBC ${message.name} has DLC ${message.dlc}, codec sent ${sample.dlc}`);
  }
  const decoded = can.decode(can.createFrame(sample.id, sample.data));
  if (!decoded) {
    failures.push(`${tag}: candied could not decode`);
    continue;
  }
  for (const signal of message.signals.values()) {
    if (!(signal.name in sample.signals)) {
      failures.push(`${tag}: DBC signal ${signal.name} has no value from the codec`);
    }
  }
  for (const [name, expected] of Object.entries(sample.signals)) {
    const bound = decoded.boundSignals.get(name);
    if (!bound) {
      failures.push(`${tag}: codec signal ${name} is not in DBC message ${message.name}`);
      continue;
    }
    seenSignals.add(name);
    const signal = bound.boundData.signal;
    // candied clamps `value` to [min, max]; check the unclamped raw·factor + offset as well.
    const unclamped = bound.rawValue * signal.factor + signal.offset;
    const tolerance = 1e-9 * Math.max(1, Math.abs(expected));
    if (Math.abs(bound.value - expected) > tolerance || Math.abs(unclamped - expected) > tolerance) {
      failures.push(`${tag}: ${name}: DBC gives ${bound.value} (raw ${bound.rawValue}), codec ${expected}`);
    }
    ++checked;
  }
}
for (const message of database.messages.values()) {
  if (!seenMessages.has(message.name)) {
    failures.push(`DBC message ${message.name} (0x${message.id.toString(16)}) never exercised`);
  }
}
for (const failure of failures.slice(0, 50)) {
  console.error('FAIL ' + failure);
}
console.log(`check_dbc: ${samples.length} frames, ${database.messages.size} DBC messages, ` +
            `${checked} signal values compared, ${failures.length} failures`);
process.exit(failures.length === 0 ? 0 : 1);
