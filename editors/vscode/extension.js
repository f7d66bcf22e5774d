// Starts `recospec lsp` for .reco files (docs/editors.md). Highlighting needs no code: it is
// the TextMate grammar in syntaxes/ (a copy of editors/reco.tmLanguage.json).
"use strict";

const { workspace } = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;

function activate() {
  const config = workspace.getConfiguration("recospec");
  const [command, ...args] = config.get("server.command", ["recospec", "lsp"]);
  const searchPath = config.get("searchPath", []);
  const server = {
    command,
    args: [...args, ...searchPath.flatMap((dir) => ["-I", dir])],
    transport: TransportKind.stdio,
  };
  client = new LanguageClient("recospec", "recospec .reco", server, {
    documentSelector: [{ language: "reco" }],
  });
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
