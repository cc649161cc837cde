// node viewer_check.cjs VIEWER_HTML WEIGHTS_CSV OUT_DIR: opens facemo-synth's viewer.html from disk
// in Debian's chromium (headless, driven by playwright-core; NODE_PATH names .tools/node_modules)
// and prints one JSON object of what it saw, for tests/synth/viewer_test.cc to judge:
//   errors          console errors and page errors while loading and seeking
//   ready, error    the page's own state (window.facemo)
//   weights_at_1s   {target: [three.js influence, weights.csv value]} at t = 1.0 s
//   audio           the audio element: src scheme, duration, readyState
//   open_t, closed_t, changed_fraction, mouth_changed_fraction: two screenshots (an open vowel and a
//                   closure, chosen from weights.csv's jawOpen) and how much of the face differs;
//   same_changed_fraction: the open one taken again (what differs by rendering alone)
//   textures        the base colour textures three.js decoded: {mesh, compressed, width, height}
// Screenshots land in OUT_DIR as open.png and closed.png.
const fs = require('fs');
const path = require('path');
const {chromium} = require('playwright-core');

const [viewer, weightsCsv, outDir] = process.argv.slice(2);

function readWeights(file) {
  const lines = fs.readFileSync(file, 'utf8').trim().split('\n');
  const names = lines[0].split(',').slice(1);
  const rows = lines.slice(1).map((l) => l.split(',').map(Number));
  return {names, rows};
}

// weights.csv at time t, linear between its frames.
function weightsAt(w, t) {
  const times = w.rows.map((r) => r[0]);
  let i = times.findIndex((x) => x > t);
  if (i <= 0) i = i === 0 ? 1 : times.length - 1;
  const a = w.rows[i - 1], b = w.rows[i];
  const u = b[0] > a[0] ? Math.min(Math.max((t - a[0]) / (b[0] - a[0]), 0), 1) : 0;
  const out = {};
  w.names.forEach((n, k) => { out[n] = a[k + 1] + u * (b[k + 1] - a[k + 1]); });
  return out;
}

(async () => {
  const result = {errors: []};
  const browser = await chromium.launch({
    executablePath: process.env.FACEMO_CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--autoplay-policy=no-user-gesture-required'],
  });
  try {
    const page = await browser.newPage({viewport: {width: 640, height: 720}});
    page.on('console', (m) => { if (m.type() === 'error') result.errors.push('console: ' + m.text()); });
    page.on('pageerror', (e) => result.errors.push('page: ' + e.message));
    page.on('requestfailed', (r) => result.errors.push('request failed: ' + r.url().slice(0, 80)));
    await page.goto('file://' + path.resolve(viewer));
    await page.waitForFunction(() => window.facemo && (window.facemo.ready || window.facemo.error),
                               null, {timeout: 60000});
    result.ready = await page.evaluate(() => window.facemo.ready);
    result.error = await page.evaluate(() => window.facemo.error);
    const w = readWeights(weightsCsv);
    const influences = await page.evaluate(() => { window.facemo.seek(1.0); return window.facemo.influences(); });
    const expected = weightsAt(w, 1.0);
    result.weights_at_1s = {};
    for (const mesh of Object.values(influences)) {
      for (const [name, value] of Object.entries(mesh)) {
        if (name in expected) result.weights_at_1s[name] = [value, expected[name]];
      }
    }
    result.audio = await page.evaluate(async () => {
      const a = document.getElementById('speech');
      if (!a) return null;
      if (a.readyState < 1) await new Promise((r) => { a.onloadedmetadata = r; a.onerror = r; setTimeout(r, 10000); });
      return {scheme: a.src.slice(0, a.src.indexOf(',') + 1), duration: a.duration, readyState: a.readyState,
        error: a.error ? a.error.code : null};
    });
    result.duration = await page.evaluate(() => window.facemo.duration);
    result.textures = await page.evaluate(() => window.facemo.textures());
    // The widest opening and the tightest closure while speaking (jawOpen, away from the ends).
    const jaw = w.names.indexOf('jawOpen');
    const inner = w.rows.filter((r) => r[0] > 0.3 && r[0] < w.rows[w.rows.length - 1][0] - 0.3);
    let open = inner[0], closed = inner[0];
    for (const r of inner) {
      if (r[jaw + 1] > open[jaw + 1]) open = r;
      if (r[jaw + 1] < closed[jaw + 1]) closed = r;
    }
    result.open_t = open[0];
    result.closed_t = closed[0];
    result.jaw_open = [open[jaw + 1], closed[jaw + 1]];
    const shoot = async (t, name) => {
      await page.evaluate((x) => window.facemo.seek(x), t);
      const png = await page.locator('#stage canvas').screenshot({path: path.join(outDir, name)});
      return png.toString('base64');
    };
    const a = await shoot(open[0], 'open.png');
    const b = await shoot(closed[0], 'closed.png');
    const again = await shoot(open[0], 'open-again.png');
    // Screenshots decoded by the browser itself; a pixel differs when any channel moves by more
    // than 24 of 255. The mouth box: the lower middle third of the picture.
    const compare = (pa, pb) => page.evaluate(async ([pa, pb]) => {
      const load = (b64) => new Promise((resolve) => {
        const img = new Image();
        img.onload = () => {
          const c = document.createElement('canvas');
          c.width = img.width; c.height = img.height;
          const g = c.getContext('2d');
          g.drawImage(img, 0, 0);
          resolve(g.getImageData(0, 0, c.width, c.height));
        };
        img.src = 'data:image/png;base64,' + b64;
      });
      const [x, y] = [await load(pa), await load(pb)];
      let changed = 0, mouth = 0, mouthPixels = 0;
      for (let r = 0; r < x.height; ++r) {
        for (let c = 0; c < x.width; ++c) {
          const i = 4 * (r * x.width + c);
          const d = Math.max(Math.abs(x.data[i] - y.data[i]), Math.abs(x.data[i + 1] - y.data[i + 1]),
                             Math.abs(x.data[i + 2] - y.data[i + 2]));
          const inMouth = r > x.height * 0.5 && r < x.height * 0.9 && c > x.width / 3 && c < 2 * x.width / 3;
          if (inMouth) ++mouthPixels;
          if (d > 24) { ++changed; if (inMouth) ++mouth; }
        }
      }
      return {width: x.width, height: x.height, changed_fraction: changed / (x.width * x.height),
        mouth_changed_fraction: mouth / mouthPixels};
    }, [pa, pb]);
    Object.assign(result, await compare(a, b));
    result.same_changed_fraction = (await compare(a, again)).changed_fraction;
  } catch (e) {
    result.errors.push('driver: ' + (e && e.message ? e.message : e));
  } finally {
    await browser.close();
  }
  process.stdout.write(JSON.stringify(result) + '\n');
})();
