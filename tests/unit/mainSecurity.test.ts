import { describe, expect, it } from 'vitest';
import { join, resolve } from 'node:path';
import {
  CONTENT_SECURITY_POLICY,
  isAllowedNavigation,
  isAllowedPermission,
  resolveAppRequest,
  secureWebPreferences,
} from '../../app/main/security.ts';

describe('Electron security policy', () => {
  it('windows are isolated and sandboxed without Node', () => {
    expect(secureWebPreferences('/p.cjs')).toMatchObject({
      contextIsolation: true,
      sandbox: true,
      nodeIntegration: false,
      webSecurity: true,
      webviewTag: false,
    });
  });
  it('the CSP allows only the app itself', () => {
    expect(CONTENT_SECURITY_POLICY).toContain("default-src 'self'");
    expect(CONTENT_SECURITY_POLICY).toContain("script-src 'self'");
    expect(CONTENT_SECURITY_POLICY).not.toMatch(/unsafe-(inline|eval)/);
  });
  it('navigation away and permissions are refused', () => {
    expect(isAllowedNavigation('atrium://app/index.html?study=x')).toBe(true);
    for (const url of [
      'https://example.com/',
      'file:///etc/passwd',
      'atrium://evil/index.html',
      'atrium://app/other.html',
      'javascript:alert(1)',
      'not a url',
    ]) {
      expect(isAllowedNavigation(url), url).toBe(false);
    }
    for (const p of ['media', 'geolocation', 'notifications', 'openExternal'])
      expect(isAllowedPermission(p)).toBe(false);
  });
  it('app:// requests resolve only inside their roots', () => {
    const roots = { web: '/srv/web', study: '/data/study' };
    expect(resolveAppRequest('atrium://app/index.html', roots)).toBe(
      resolve('/srv/web/index.html'),
    );
    expect(resolveAppRequest('atrium://app/', roots)).toBe(resolve('/srv/web/index.html'));
    expect(resolveAppRequest('atrium://app/study/chunks/mr-000.gz', roots)).toBe(
      join('/data/study', 'chunks/mr-000.gz'),
    );
    for (const bad of [
      'atrium://app/../../etc/passwd',
      'atrium://app/%2e%2e/%2e%2e/etc/passwd',
      'atrium://app/study/..%2f..%2fetc%2fpasswd',
      'atrium://app/a%00b',
      'atrium://app/%E0%A4%A',
      'atrium://other/index.html',
      'https://app/index.html',
      'atrium://app/study',
    ]) {
      const r = resolveAppRequest(bad, roots);
      expect(
        r === null || r.startsWith('/srv/web/') || r.startsWith('/data/study/'),
        `${bad} → ${r}`,
      ).toBe(true);
      expect(r).not.toBe('/etc/passwd');
    }
    expect(resolveAppRequest('atrium://app/study/manifest.json', { web: '/srv/web' })).toBeNull();
  });
});
