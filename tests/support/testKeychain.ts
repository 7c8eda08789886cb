/**
 * A keychain for the tests of the desktop's PACS credentials (app/main/pacsCredentials.ts),
 * shaped as Electron's `safeStorage` is. It stands in for the OS keychain, which Electron's
 * safeStorage reaches and which cannot run here (no Electron binary, no secret service): a real
 * cipher, AES-256-GCM through node:crypto, with a random key held in the test process only — so
 * what the store writes is really encrypted (a file never holds a secret in clear), a value
 * sealed under another key or altered is refused as safeStorage's decryptString refuses it, and
 * `available: false` / `backend: 'basic_text'` are the keychain-less machines to refuse.
 */
import { createCipheriv, createDecipheriv, randomBytes } from 'node:crypto';
import type { Keychain } from '../../app/main/pacsCredentials.ts';

export interface TestKeychain extends Keychain {
  /** Whether the "OS" can encrypt now (false: no keychain). */
  available: boolean;
  /** Linux's backend as safeStorage reports it ('basic_text': a fixed key), or none (macOS…). */
  backend?: string;
  /** How many values it sealed. */
  sealed: number;
}

export function testKeychain(o: { available?: boolean; backend?: string } = {}): TestKeychain {
  const key = randomBytes(32);
  const k: TestKeychain = {
    available: o.available ?? true,
    ...(o.backend ? { backend: o.backend } : {}),
    sealed: 0,
    isEncryptionAvailable: () => k.available,
    encryptString(plain) {
      if (!k.available) throw new Error('Error while encrypting the text provided to safeStorage');
      const iv = randomBytes(12);
      const c = createCipheriv('aes-256-gcm', key, iv);
      const body = Buffer.concat([c.update(plain, 'utf8'), c.final()]);
      k.sealed++;
      return Buffer.concat([iv, c.getAuthTag(), body]);
    },
    decryptString(b) {
      try {
        const d = createDecipheriv('aes-256-gcm', key, b.subarray(0, 12));
        d.setAuthTag(b.subarray(12, 28));
        return Buffer.concat([d.update(b.subarray(28)), d.final()]).toString('utf8');
      } catch {
        // safeStorage's own words; never the value.
        throw new Error(
          'Error while decrypting the ciphertext provided to safeStorage.decryptString.',
        );
      }
    },
  };
  if (o.backend) k.getSelectedStorageBackend = () => k.backend ?? 'unknown';
  return k;
}
