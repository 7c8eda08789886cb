/**
 * The virtual occluder's controls: the Occluder section (show, catalogue size, waist, φ,
 * opacity, cable, pose fields, reset), the translate/rotate gizmo on the device, and the defect
 * caliper. An edit previews through the projection and commits to the document (buttons and
 * fields at once, sliders at a low rate); a gizmo drag goes to Awareness while it lasts (others
 * see the device move) and commits on release.
 */
import * as THREE from 'three';
import { TransformControls } from 'three/addons/controls/TransformControls.js';
import type { V3 } from '../../shared/math/vec3.ts';
import { setOccluder } from '../../shared/scene/sceneDoc.ts';
import type { AppContext, Panel } from '../context/appContext.ts';
import { toViewport } from '../gpu/cameraView.ts';
import { createCaliper, type Caliper } from './caliper.ts';
import { select } from '../dom/dom.ts';
import { createOccluderPanel, type Device, type OccluderPanel } from './occluderPanel.ts';

export interface DevicePanel extends Panel {
  readonly occluder: OccluderPanel;
  readonly caliper: Caliper;
  /** The caliper's section (it sits after the occluder's). */
  readonly caliperRoot: HTMLElement;
  /** Is a click on the canvas the gizmo's (a drag or one of its handles), not a pick? */
  gizmoHasPointer(): boolean;
}

export function createDevicePanel(ctx: AppContext, overlay: HTMLElement): DevicePanel {
  const { projection: pj, doc, me, viewer, session, commits } = ctx;
  const device = () => pj.shown.occluder;
  /** The document's pose for a world pose (an offset from the septum for a following device). */
  const stored = (p: Pick<Device, 'position' | 'rotation'>, frame = pj.scene.occluder.frame) => {
    const s = pj.toStored(p, frame) ?? p;
    return { position: s.position, rotation: s.rotation };
  };

  // The gizmo: three.js TransformControls on an anchor that mirrors the device shown.
  const anchor = new THREE.Object3D();
  viewer.scene.add(anchor);
  const gizmo = new TransformControls(viewer.camera, viewer.renderer.domElement);
  gizmo.attach(anchor);
  gizmo.setSize(0.8);
  const helper = gizmo.getHelper();
  viewer.scene.add(helper);
  let wanted = false;
  /** Put the gizmo on the device; a frame is drawn only when the gizmo shows or hides. */
  const placeGizmo = () => {
    if (gizmo.dragging) return;
    const visible = wanted && device().visible;
    if (!visible && !helper.visible) return; // nothing on screen changes
    anchor.position.fromArray(device().position);
    anchor.quaternion.fromArray(device().rotation);
    helper.visible = visible;
    gizmo.enabled = visible;
    viewer.requestRender();
  };
  const dragPose = () => ({
    position: anchor.position.toArray() as V3,
    rotation: anchor.quaternion.toArray() as Device['rotation'],
  });
  gizmo.addEventListener('dragging-changed', (e) => {
    const dragging = (e as unknown as { value: boolean }).value;
    viewer.controls.enabled = !dragging;
    if (dragging) return;
    session.awareness.setLocalStateField('drag', null);
    setOccluder(doc, stored(dragPose()), me);
    pj.endPreview('occluder.drag');
  });
  gizmo.addEventListener('change', () => viewer.requestRender());
  gizmo.addEventListener('objectChange', () => {
    const pose = dragPose();
    session.awareness.setLocalStateField('drag', pose);
    pj.preview('occluder.drag', (s) => Object.assign(s.occluder, pose));
  });

  const write = (next: Device) => {
    setOccluder(doc, { ...next, ...stored(next, next.frame) }, me);
    pj.endPreview('occluder.edit');
  };
  const occluder = createOccluderPanel(
    device,
    ctx.home,
    (next) => {
      pj.preview('occluder.edit', (s) => (s.occluder = structuredClone(next)));
      commits.soon('occluder', () => write(next), 120);
    },
    () => pj.config.occluder,
    (selected) => {
      wanted = selected;
      placeGizmo();
    },
  );
  const mode = select('Gizmo mode', ['translate', 'rotate'], 'translate', (v) =>
    gizmo.setMode(v as 'translate' | 'rotate'),
  );
  occluder.root.append(mode.root);

  const caliper = createCaliper(overlay, (size) =>
    setOccluder(doc, { waistMm: size.waistDiameterMm }, me),
  );
  const offFrame = viewer.on('frame', () => caliper.layout((p) => toViewport(viewer, p)));
  // A device that follows the septum moves every frame while the heart beats: so does the gizmo.
  const offFollow = pj.on('frame', () => {
    if (pj.scene.occluder.frame === 'septum') placeGizmo();
  });
  const offChange = pj.on('change', () => {
    if (!commits.pending('occluder')) occluder.sync();
    placeGizmo();
  });
  placeGizmo();
  return {
    root: occluder.root,
    occluder,
    caliper,
    caliperRoot: caliper.root,
    gizmoHasPointer: () => gizmo.dragging || (helper.visible && gizmo.axis !== null),
    dispose() {
      offFrame();
      offFollow();
      offChange();
      gizmo.detach();
      gizmo.dispose();
      viewer.scene.remove(helper, anchor);
    },
  };
}
