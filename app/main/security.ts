/**
 * Security policy of the Electron shell as plain functions, so vitest checks them without the
 * Electron binary: window preferences, CSP, navigation and permission decisions, and resolving
 * app:// requests strictly inside the allowed roots.
 */
import { resolve, sep } from 'node:path';

export const APP_SCHEME = 'atrium';
export const APP_ORIGIN = `${APP_SCHEME}://app`;

/** The only page origin the window may show. */
export const CONTENT_SECURITY_POLICY = [
  "default-src 'self'",
  "script-src 'self'",
  "style-src 'self'",
  "img-src 'self' data: blob:",
  "connect-src 'self' ws: wss:", // the signaling server and relay the invite names
  "worker-src 'self' blob:",
  "object-src 'none'",
  "base-uri 'none'",
  "form-action 'none'",
  "frame-ancestors 'none'",
].join('; ');

export function secureWebPreferences(preloadPath: string) {
  return {
    preload: preloadPath,
    contextIsolation: true,
    sandbox: true,
    nodeIntegration: false,
    nodeIntegrationInWorker: false,
    nodeIntegrationInSubFrames: false,
    webSecurity: true,
    allowRunningInsecureContent: false,
    webviewTag: false,
    spellcheck: false,
    navigateOnDragDrop: false,
  } as const;
}

/** Navigation is allowed only within the app's own page (e.g. a query change), never away. */
export function isAllowedNavigation(url: string): boolean {
  try {
    const u = new URL(url);
    return `${u.protocol}//${u.host}` === APP_ORIGIN && u.pathname === '/index.html';
  } catch {
    return false;
  }
}

/** Permissions the renderer may get: none so far (no camera, microphone, geolocation, …). */
export function isAllowedPermission(_permission: string): boolean {
  return false;
}

export interface AppRoots {
  /** The built renderer (dist/web). */
  web: string;
  /** The open study package, served at app://app/study/. */
  study?: string;
}

/**
 * Map an atrium://app/... URL to a file inside one of the roots, or null. Rejects other hosts,
 * encoded traversal ("..%2f"), NUL bytes and anything resolving outside its root.
 */
export function resolveAppRequest(url: string, roots: AppRoots): string | null {
  let u: URL;
  try {
    u = new URL(url);
  } catch {
    return null;
  }
  if (u.protocol !== `${APP_SCHEME}:` || u.host !== 'app') return null;
  let path: string;
  try {
    path = decodeURIComponent(u.pathname);
  } catch {
    return null;
  }
  if (path.includes('\0') || path.includes('\\')) return null;
  let root = roots.web;
  if (path.startsWith('/study/')) {
    if (!roots.study) return null;
    root = roots.study;
    path = path.slice('/study'.length);
  }
  if (path === '/' || path === '') path = '/index.html';
  const rootAbs = resolve(root);
  const file = resolve(rootAbs, `.${path}`);
  return file.startsWith(rootAbs + sep) ? file : null;
}
