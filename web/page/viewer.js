// The formed sheet in 3D (formed.glb) with Debian's three.js, loaded only when a job has one.
export async function showGlb(container, url) {
  const THREE = await import('/three/build/three.module.js');
  const { GLTFLoader } = await import('/three/examples/jsm/loaders/GLTFLoader.js');
  const { OrbitControls } = await import('/three/examples/jsm/controls/OrbitControls.js');
  container.replaceChildren();
  const width = container.clientWidth || 640;
  const height = container.clientHeight || 384;
  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setSize(width, height);
  container.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf0f0f0);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 1.0));
  const camera = new THREE.PerspectiveCamera(45, width / height, 0.1, 10000);
  const controls = new OrbitControls(camera, renderer.domElement);
  new GLTFLoader().load(url, (gltf) => {
    scene.add(gltf.scene);
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const size = box.getSize(new THREE.Vector3()).length();
    const centre = box.getCenter(new THREE.Vector3());
    camera.position.copy(centre).add(new THREE.Vector3(0, -size, size));
    controls.target.copy(centre);
    controls.update();
  });
  const draw = () => { renderer.render(scene, camera); requestAnimationFrame(draw); };
  draw();
}
