/** Where the Electron binary is, or why it is not there (it cannot be downloaded on every machine). */
import { createRequire } from 'node:module';
import { existsSync } from 'node:fs';

export function electronBinary(): { path: string } | { missing: string } {
  try {
    const path = createRequire(import.meta.url)('electron') as unknown as string;
    if (typeof path === 'string' && existsSync(path)) return { path };
    return { missing: `the electron package points at ${String(path)}, which does not exist` };
  } catch {
    // electron's own message says to delete node_modules/electron and reinstall, which changes
    // nothing where its download is blocked: say what is true and what to do instead.
    return {
      missing:
        "the Electron binary is not installed: npm skips electron's install script (package.json allowScripts), and its download needs github.com. Where that is reachable, `node node_modules/electron/install.js` fetches it",
    };
  }
}
