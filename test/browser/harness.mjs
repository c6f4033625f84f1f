// Shared by the browser tests (operator_page.mjs, acceptance_pages.mjs, unit_serial.mjs):
// command-line arguments, child processes that announce themselves on stdout, and their end.
import { spawn } from 'node:child_process';
import path from 'node:path';
import readline from 'node:readline';

// The value after `name` on the command line, or `fallback`; exits 2 naming it when required.
export function arg(name, fallback) {
  const i = process.argv.indexOf(name);
  if (i >= 0 && i + 1 < process.argv.length) return process.argv[i + 1];
  if (fallback !== undefined) return fallback;
  console.error(`${path.basename(process.argv[1])}: ${name} is required`);
  process.exit(2);
}

// Children started with startChild, ended by stopChildren (last first).
const children = [];

// A child whose first stdout line matching `re` resolves the promise (with the match); its
// output is in the error when it exits or prints nothing usable in 30 s.
export function startChild(bin, args, re, what) {
  const child = spawn(bin, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  children.push(child);
  const output = [];
  child.stderr.on('data', (d) => output.push(d.toString()));
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${what} printed nothing usable in 30 s:\n${output.join('')}`)), 30000);
    child.on('exit', (code) => reject(new Error(`${what} exited (${code}):\n${output.join('')}`)));
    readline.createInterface({ input: child.stdout }).on('line', (line) => {
      output.push(line + '\n');
      const m = line.match(re);
      if (m) {
        clearTimeout(timer);
        resolve(m);
      }
    });
  });
}

// `signal` (SIGTERM unless given) to every child still running, SIGKILL after 10 s.
export async function stopChildren(signal = 'SIGTERM') {
  for (const child of children.reverse()) {
    if (child.exitCode !== null) continue;
    child.kill(signal);
    await new Promise((r) => {
      const t = setTimeout(() => {
        child.kill('SIGKILL');
        r();
      }, 10000);
      child.on('exit', () => {
        clearTimeout(t);
        r();
      });
    });
  }
}
