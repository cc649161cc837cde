// Re-textures a head with KTX2 (Basis Universal, KHR_texture_basisu), as web pipelines deliver
// them: every PNG, JPEG or WebP texture encoded by the Basis encoder (ktx2-encoder's WebAssembly
// build of BinomialLLC/basis_universal) through glTF Transform, the images decoded by sharp.
// Usage: node ktx2_head.mjs IN.glb OUT.glb etc1s|uastc   (NODE_PATH: .tools/node_modules)
import {createRequire} from 'module';
import path from 'path';
import {pathToFileURL} from 'url';

// ESM ignores NODE_PATH: the packages are resolved from it by hand.
const modules = process.env.NODE_PATH;
const require = createRequire(path.join(modules, 'noop.js'));
const load = (file) => import(pathToFileURL(file).href);
// The ES module builds (dist/index.js), the ones ktx2-encoder imports: one Document class.
const {NodeIO} = await load(path.join(modules, '@gltf-transform/core/dist/index.js'));
const {ALL_EXTENSIONS} = await load(path.join(modules, '@gltf-transform/extensions/dist/index.js'));
const {ktx2} = await load(path.join(modules, 'ktx2-encoder/dist/gltf-transform/index.js'));
const sharp = require('sharp');

const [input, output, mode] = process.argv.slice(2);
if (!input || !output || (mode !== 'etc1s' && mode !== 'uastc')) {
  console.error('usage: node ktx2_head.mjs IN.glb OUT.glb etc1s|uastc');
  process.exit(2);
}
const decode = async (bytes) => {
  const {data, info} = await sharp(bytes).ensureAlpha().raw().toBuffer({resolveWithObject: true});
  return {data: new Uint8Array(data), width: info.width, height: info.height};
};
const io = new NodeIO().registerExtensions(ALL_EXTENSIONS);
const doc = await io.read(input);
await doc.transform(ktx2({isUASTC: mode === 'uastc', generateMipmap: true, imageDecoder: decode}));
await io.write(output, doc);
