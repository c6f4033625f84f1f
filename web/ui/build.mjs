// Builds the operator page: esbuild bundles src/main.js (with uPlot) into OUT/app.js and
// src/app.css (with uPlot's CSS) into OUT/app.css, and copies index.html. Run by the CMake
// target fogrig_web_ui:  node build.mjs --out DIR --node-modules DIR
import { copyFileSync, mkdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

function arg(name) {
  const i = process.argv.indexOf(name);
  if (i < 0 || i + 1 >= process.argv.length) {
    console.error(`build.mjs: ${name} DIR is required`);
    process.exit(2);
  }
  return path.resolve(process.argv[i + 1]);
}

const here = path.dirname(fileURLToPath(import.meta.url));
const out = arg('--out');
const nodeModules = arg('--node-modules');
const require = createRequire(path.join(nodeModules, 'noop.js'));
const esbuild = require('esbuild');

mkdirSync(out, { recursive: true });
const common = {
  bundle: true,
  minify: true,
  sourcemap: false,
  nodePaths: [nodeModules],
  logLevel: 'warning',
  legalComments: 'eof',
};
await esbuild.build({
  ...common,
  entryPoints: [path.join(here, 'src/main.js')],
  outfile: path.join(out, 'app.js'),
  format: 'esm',
  target: ['es2020'],
});
await esbuild.build({
  ...common,
  entryPoints: [path.join(here, 'src/app.css')],
  outfile: path.join(out, 'app.css'),
});
copyFileSync(path.join(here, 'index.html'), path.join(out, 'index.html'));
