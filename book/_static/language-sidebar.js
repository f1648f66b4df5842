// Show, in the left sidebar, only the table of contents of the page's own language.
//
// _toc.yml lists the English parts, then the Chinese parts, then the shared reference pages. On a page
// under book/en/ (or book/zh/) this hides every sidebar part whose chapters all live in the other
// language's folder, together with that part's caption. Shared pages (the landing page, the terminology
// table) keep the whole list, so a reader can choose a language there. (book/_ext/twin_links.py adds it.)
(function () {
  "use strict";
  var languageOf = function (url) {
    var match = /\/book\/(en|zh)\//.exec(url);
    return match ? match[1] : null;
  };
  var hideOtherLanguage = function () {
    var pageLanguage = languageOf(window.location.pathname);
    if (!pageLanguage) {
      return;
    }
    document.querySelectorAll(".bd-sidebar-primary ul.bd-sidenav").forEach(function (list) {
      var languages = Array.prototype.map.call(list.querySelectorAll("a[href]"), function (link) {
        return languageOf(link.href);
      });
      var foreign = languages.length > 0 && languages.every(function (language) {
        return language !== null && language !== pageLanguage;
      });
      if (!foreign) {
        return;
      }
      list.hidden = true;
      list.classList.add("other-language-toc");
      var caption = list.previousElementSibling;
      if (caption && caption.classList.contains("caption")) {
        caption.hidden = true;
        caption.classList.add("other-language-toc");
      }
    });
  };
  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", hideOtherLanguage);
  } else {
    hideOtherLanguage();
  }
})();
