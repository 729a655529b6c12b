// Load glTF/GLB files with three.js GLTFLoader (as a browser or an engine's web viewer would)
// and print, per file, the animations it found with their durations, and the skinned meshes
// and bones of the scene, as one JSON array. Per animation, "unbound" counts the tracks whose
// node three.js's PropertyBinding cannot find in the loaded scene (an engine's mixer would
// drop them).
// Usage: node list-animations.mjs FILE...   (exit 1 when a file fails to load)
// Runs in plain Node: the files carry no textures, so no DOM or image decoder is needed.
import { readFile } from "node:fs/promises";
import path from "node:path";
import { PropertyBinding } from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";

function unbound(scene, clip) {
  return clip.tracks.filter((t) => {
    const parsed = PropertyBinding.parseTrackName(t.name);
    return !PropertyBinding.findNode(scene, parsed.nodeName);
  }).length;
}

function parse(loader, bytes) {
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return new Promise((resolve, reject) => loader.parse(buffer, "", resolve, reject));
}

const out = [];
let failed = false;
for (const file of process.argv.slice(2)) {
  try {
    const gltf = await parse(new GLTFLoader(), await readFile(file));
    const bones = [];
    let skinned = 0;
    gltf.scene.traverse((o) => {
      if (o.isBone) bones.push(o.name);
      if (o.isSkinnedMesh) skinned += 1;
    });
    out.push({
      file: path.basename(file),
      animations: gltf.animations.map((a) => ({
        name: a.name, duration: a.duration, tracks: a.tracks.length,
        valid: a.validate(), unbound: unbound(gltf.scene, a),
      })),
      skinned_meshes: skinned,
      bones,
    });
  } catch (err) {
    failed = true;
    out.push({ file: path.basename(file), error: String(err && err.message || err) });
  }
}
process.stdout.write(JSON.stringify(out));
process.exit(failed ? 1 : 0);
