// glTF-Transform's `copy` from the pinned packages: read the asset with every extension
// registered and write it back, which is what `gltf-transform copy IN OUT` does. Used by
// benches/compare.sh as the I/O-only reference (no CLI package is pinned, so the two
// library calls stand in for it).
//
// Usage: node tools/gltf-transform-copy.mjs IN OUT
import { NodeIO } from "@gltf-transform/core";
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";

const [input, output] = process.argv.slice(2);
if (!input || !output) {
  console.error("usage: node gltf-transform-copy.mjs IN OUT");
  process.exit(2);
}
const io = new NodeIO().registerExtensions(ALL_EXTENSIONS);
const document = await io.read(input);
await io.write(output, document);
